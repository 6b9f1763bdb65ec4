"""VRPN reconnects: a server that restarts on the same port with other numeric ids must still
yield the right names (id tables are cleared on every reconnect), and a client started before
its server connects once the server appears."""
from __future__ import annotations

from hil_stub.mocap import VrpnServer
from tb_helpers import ScriptedServer, free_port, wait_for

from tracking_bridge.sources import vrpn_wire as w
from tracking_bridge.sources.vrpn import VrpnSource


def _both_free_port() -> int:
    import socket
    for _ in range(50):
        p = free_port()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as u:
            try:
                u.bind(("127.0.0.1", p))
                return p
            except OSError:
                continue
    raise RuntimeError("no port free on TCP and UDP")


def test_server_restart_with_new_ids_keeps_names(rejects):
    port = _both_free_port()
    got = []
    first = VrpnServer(port=port).start()
    first.add_tracker("Rigid Body 1")
    first.add_tracker("Rigid Body 2")
    src = VrpnSource("t", rejects, "127.0.0.1", port, names={"Rigid Body 1", "Rigid Body 2"},
                     retry=0.1)
    src.start(got.extend)
    try:
        assert src.connected.wait(5) and wait_for(lambda: first.client_count == 1)
        first.report_many([("Rigid Body 1", (1, 0, 0), (0, 0, 0, 1), None, 0),
                           ("Rigid Body 2", (2, 0, 0), (0, 0, 0, 1), None, 0)])
        assert wait_for(lambda: len(got) == 2)
        old_ids = dict(src.senders)
        first.stop()
        assert wait_for(lambda: not src.connected.is_set())
        # Same port, other build: trackers registered in the other order, ids shifted.
        second = VrpnServer(port=port, id_base=5).start()
        try:
            second.add_tracker("Someone else")
            second.add_tracker("Rigid Body 2")
            second.add_tracker("Rigid Body 1")
            assert wait_for(lambda: second.client_count == 1, timeout=5)
            assert wait_for(lambda: "Rigid Body 1" in src.senders.values())
            assert src.senders != old_ids
            second.report_many([("Rigid Body 1", (10, 0, 0), (0, 0, 0, 1), None, 0),
                                ("Rigid Body 2", (20, 0, 0), (0, 0, 0, 1), None, 0),
                                ("Someone else", (30, 0, 0), (0, 0, 0, 1), None, 0)])
            assert wait_for(lambda: len(got) == 4)
        finally:
            second.stop()
    finally:
        src.stop()
    assert [(p.name, p.pos[0]) for p in got[2:]] == [("Rigid Body 1", 10), ("Rigid Body 2", 20)]
    assert src.connects == 2


def test_client_started_before_server(rejects):
    port = _both_free_port()
    got = []
    src = VrpnSource("t", rejects, "127.0.0.1", port, transport="udp", retry=0.1,
                     lob_interval=0.2)
    src.start(got.extend)
    try:
        assert not src.connected.wait(0.3)
        with VrpnServer(port=port) as server:
            server.add_tracker("T")
            assert src.connected.wait(5) and wait_for(lambda: server.udp_client_count == 1)
            server.report("T", (0.5, 0, 0), (0, 0, 0, 1))
            assert wait_for(lambda: len(got) == 1)
    finally:
        src.stop()
    assert got[0].name == "T" and got[0].pos == (0.5, 0, 0)


def test_ids_of_the_old_server_are_forgotten(rejects):
    """After a restart, id 1 means whatever the new server describes: a report that arrives
    before that description waits for it instead of taking the old server's name."""
    def desc(kind, ident, name):
        raw = name.encode() + b"\0"
        return w.frame(ident, kind, len(raw).to_bytes(4, "big") + raw)

    def report(x):
        return w.frame(1, 4, w.POS_QUAT.pack(0, 0, x, 0, 0, 0, 0, 0, 1))

    first = [desc(-1, 1, "Old body"), desc(-2, 4, w.POS_QUAT_NAME), report(1.0)]
    second = [report(2.0), desc(-2, 4, w.POS_QUAT_NAME), desc(-1, 1, "New body")]
    server = ScriptedServer([first, second])
    got = []
    src = VrpnSource("t", rejects, "127.0.0.1", server.port, retry=0.05)
    src.start(got.extend)
    try:
        assert wait_for(lambda: len(got) == 2)
    finally:
        src.stop()
    assert [(p.name, p.pos[0]) for p in got] == [("Old body", 1.0), ("New body", 2.0)]
