"""Malformed VRPN input is counted and survived: bad cookie, broken framing, wrong Pos_Quat
length, undescribed ids, garbage datagrams; the client keeps (or regains) its stream."""
from __future__ import annotations

import socket
import struct

from hil_stub.mocap import VrpnServer
from tb_helpers import ScriptedServer, wait_for

from tracking_bridge.sources import vrpn_wire as w
from tracking_bridge.sources.vrpn import VrpnSource

PQ = w.POS_QUAT_NAME


def desc(kind, ident, name):
    raw = name.encode() + b"\0"
    return w.frame(ident, kind, struct.pack("!i", len(raw)) + raw)


def pos_quat(sender, mtype, x, length=64):
    body = w.POS_QUAT.pack(0, 0, x, 0, 0, 0, 0, 0, 1)
    return w.frame(sender, mtype, body[:length] if length <= 64 else body + b"\0" * (length - 64))


def run_client(server, rejects, n, **kw):
    got = []
    src = VrpnSource("t", rejects, "127.0.0.1", server.port, retry=0.05, **kw)
    src.start(got.extend)
    try:
        assert wait_for(lambda: len(got) >= n, timeout=5), rejects.snapshot()
    finally:
        src.stop()
    return got, src


def test_bad_cookie_rejected_then_good_server(rejects):
    good = [desc(-1, 1, "T"), desc(-2, 4, PQ), pos_quat(1, 4, 7.0)]
    server = ScriptedServer([[], good], cookies=[b"vrpn: ver. 06.00  0".ljust(24, b"\0"), w.make_cookie("07.33")])
    got, src = run_client(server, rejects, 1)
    assert rejects.counts["bad_cookie"] == 1
    assert got[0].name == "T" and got[0].pos[0] == 7.0


def test_bad_length_field_forces_a_clean_reconnect(rejects):
    # the report framed before the bad header in the same segment is still delivered
    broken = [desc(-1, 1, "T"), desc(-2, 4, PQ) + pos_quat(1, 4, 4.0) + struct.pack("!iiiiii", 10, 0, 0, 1, 4, 0)]
    good = [desc(-1, 2, "T"), desc(-2, 3, PQ), pos_quat(2, 3, 5.0)]
    got, src = run_client(ScriptedServer([broken, good]), rejects, 2)
    assert rejects.counts["bad_header"] == 1
    assert [p.pos[0] for p in got] == [4.0, 5.0] and src.connects == 2


def test_wrong_pos_quat_length_and_bad_description_are_skipped(rejects):
    script = [desc(-1, 1, "T"), desc(-2, 4, PQ), pos_quat(1, 4, 1.0, length=56),
              pos_quat(1, 4, 2.0, length=72), w.frame(2, -1, struct.pack("!i", 500) + b"x" * 8),
              pos_quat(1, 4, 3.0)]
    got, src = run_client(ScriptedServer([script]), rejects, 1)
    assert rejects.counts["bad_pos_quat_length"] == 2
    assert rejects.counts["bad_description"] == 1
    assert [p.pos[0] for p in got] == [3.0] and src.connects == 1


def test_reports_wait_for_their_description_or_are_dropped(rejects):
    script = [desc(-2, 4, PQ), pos_quat(9, 4, 1.0), pos_quat(8, 4, 2.0), desc(-1, 9, "Late")]
    server = ScriptedServer([script])
    got = []
    src = VrpnSource("t", rejects, "127.0.0.1", server.port, pending_age=0.2)
    src.start(got.extend)
    try:
        assert wait_for(lambda: len(got) == 1)
        # id 8 is never described: dropped and counted once it is too old
        assert wait_for(lambda: rejects.counts["undescribed"] == 1, timeout=2)
    finally:
        src.stop()
    assert got[0].name == "Late" and got[0].pos[0] == 1.0


def test_ids_described_anew_on_one_connection_are_followed(rejects):
    """Names come from the descriptions, never the numbers: a sender id renamed to a body we
    do not want, or a type id renamed to velocity, stops delivering under the old name."""
    vel = "vrpn_Tracker Velocity"
    script = [desc(-1, 1, "T"), desc(-2, 4, PQ), pos_quat(1, 4, 1.0),
              desc(-1, 1, "U"), pos_quat(1, 4, 2.0),           # id 1 is now U: not delivered
              desc(-1, 2, "T"), pos_quat(2, 4, 3.0),
              desc(-2, 4, vel), pos_quat(2, 4, 4.0),           # type 4 is now velocity
              desc(-2, 5, PQ), pos_quat(2, 5, 5.0)]
    server = ScriptedServer([script])
    got = []
    src = VrpnSource("t", rejects, "127.0.0.1", server.port, names={"T"})
    src.start(got.extend)
    try:
        assert wait_for(lambda: got and got[-1].pos[0] == 5.0)
    finally:
        src.stop()
    assert {p.pos[0] for p in got} <= {1.0, 3.0, 5.0} and {p.name for p in got} == {"T"}
    assert len(got) + src.superseded == 3 and rejects.total() == 0


def test_garbage_datagrams_do_not_stop_udp_delivery(rejects):
    with VrpnServer(port=0) as server:
        server.add_tracker("T")
        got = []
        src = VrpnSource("t", rejects, "127.0.0.1", server.port, transport="udp")
        src.start(got.extend)
        try:
            assert wait_for(lambda: server.udp_client_count == 1)
            addr = server._clients[0].udp_addr
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as g:
                g.sendto(b"\xff" * 7, addr)                                  # shorter than a header
                g.sendto(struct.pack("!iiiiii", 3, 0, 0, 1, 2, 0), addr)     # length < 24
                g.sendto(pos_quat(1, 2, 9.0)[:40], addr)                     # truncated message
            server.report("T", (4.0, 0, 0), (0, 0, 0, 1))
            assert wait_for(lambda: len(got) == 1 and rejects.total() >= 3)
        finally:
            src.stop()
    assert got[0].pos[0] == 4.0 and src.connects == 1
    assert rejects.counts["bad_header"] == 1 and rejects.counts["truncated"] == 2


def test_server_survives_garbage_lobs_and_cookies():
    with VrpnServer(port=0) as server:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as u:
            for junk in (b"\xff\xfe", b"127.0.0.1 80\0", b"127.0.0.1 notaport\0"):
                u.sendto(junk, ("127.0.0.1", server.port))
        bad = socket.create_connection(("127.0.0.1", server.port))
        bad.sendall(b"HTTP/1.1 GET /\r\n".ljust(24, b" "))
        assert wait_for(lambda: server.rejected["bad_cookie"] == 1 and server.rejected["bad_lob"] == 3)
        bad.close()
        ok = socket.create_connection(("127.0.0.1", server.port))
        ok.sendall(w.make_cookie())
        assert wait_for(lambda: server.client_count == 1)
        ok.close()
