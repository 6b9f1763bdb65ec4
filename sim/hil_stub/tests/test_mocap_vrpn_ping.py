"""The HIL's VRPN server answers upstream clients' pings as a stock vrpn_server does: a pong
from the pinged tracker's sender, for the trackers it serves only. An upstream-style client
(upstream_vrpn_client.py: vrpn_BaseClass's ping cycle, five remotes per device like
vrpn_print_devices) sees no "No response from server" over 30 s; pinging a device the server
does not serve reproduces the warnings and errors upstream prints."""
import socket
import struct
import time

import pytest

from hil_stub.mocap import VrpnServer
from mocap_helpers import run_until
from upstream_vrpn_client import UpstreamClient, describe, frame


def read_exact(sock, n: int) -> bytes:
    out = b""
    while len(out) < n:
        chunk = sock.recv(n - len(out))
        assert chunk, "server closed"
        out += chunk
    return out


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_a_ping_for_a_served_tracker_gets_a_pong_from_that_tracker(transport):
    with VrpnServer(port=0) as server:
        server.add_tracker("epuck1")
        server.add_tracker("epuck2")
        c = UpstreamClient("127.0.0.1", server.port, ["epuck2", "Tracker0"], objects=2,
                           transport=transport)
        try:
            assert run_until([c], lambda: c.pongs["epuck2"] >= 1, timeout=5.0)
            run_until([c], lambda: False, timeout=0.3)
        finally:
            c.close()
    assert not any(r.unanswered for r in c.remotes if r.device == "epuck2")
    assert c.pongs["epuck1"] == 0                       # nobody pinged it
    assert c.pongs["Tracker0"] == 0                     # not served: no pong, as upstream
    assert all(r.unanswered for r in c.remotes if r.device == "Tracker0")
    assert server.pings["answered"] >= 2 and server.pings["unknown_sender"] >= 2


def test_the_pong_bytes_name_the_tracker_and_the_pong_type():
    """Raw check, independent of the test client: header length 24 (no payload), the server's
    own ids for the tracker and `vrpn_Base pong_message`, a server-clock time."""
    clock = [1000.25]
    with VrpnServer(port=0, clock=lambda: clock[0]) as server:
        server.add_tracker("Rigid Body 1")
        with socket.create_connection(("127.0.0.1", server.port), timeout=2) as s:
            s.sendall(b"vrpn: ver. 07.35  0".ljust(24, b"\0"))
            s.sendall(describe(7, -1, "Rigid Body 1") + describe(3, -2, "vrpn_Base ping_message")
                      + describe(4, -1, "VRPN Control"))
            s.sendall(frame(4, 3, b"", 1.0))                # ping from "VRPN Control": no device
            s.sendall(frame(7, 9, b"", 1.0))                # an undescribed type: ignored
            s.sendall(frame(7, 3, b"", 1.0))                # ping for Rigid Body 1
            s.settimeout(2.0)
            assert read_exact(s, 24).startswith(b"vrpn: ver. 07.")
            senders, types, got = {}, {}, None
            while got is None:
                length, sec, usec, sender, mtype, _ = struct.unpack("!iiiiii", read_exact(s, 24))
                payload = read_exact(s, (length - 24 + 7) & ~7)[:length - 24]
                if mtype in (-1, -2):
                    n = struct.unpack_from("!i", payload)[0]
                    (senders if mtype == -1 else types)[sender] = payload[4:4 + n - 1].decode()
                elif types.get(mtype) == "vrpn_Base pong_message":
                    got = (length, senders[sender], sec + usec * 1e-6)
    assert got == (24, "Rigid Body 1", 1000.25)
    assert server.pings == {"answered": 1, "unknown_sender": 1}


def test_malformed_client_descriptions_are_counted_and_the_connection_survives():
    with VrpnServer(port=0) as server:
        server.add_tracker("epuck1")
        with socket.create_connection(("127.0.0.1", server.port), timeout=2) as s:
            s.sendall(b"vrpn: ver. 07.38  0".ljust(24, b"\0"))
            s.sendall(frame(1, -1, struct.pack("!i", 500) + b"x\0", 0.0))   # length beyond payload
            s.sendall(frame(1, -2, b"\0", 0.0))                              # too short
            deadline = time.time() + 2
            while server.rejected["bad_description"] < 2 and time.time() < deadline:
                time.sleep(0.01)
            assert server.rejected["bad_description"] == 2
            assert server.client_count == 1
        c = UpstreamClient("127.0.0.1", server.port, ["epuck1"], objects=1)
        try:
            assert run_until([c], lambda: c.pongs["epuck1"] >= 1, timeout=5.0)
        finally:
            c.close()


@pytest.mark.slow
def test_upstream_clients_see_no_no_response_over_30_s(make_stub):
    """Three robots streaming; the served clients (vrpn_print_devices' default UDP transport,
    and plain TCP) re-check every second (a new ping cycle one second after each pong), so the
    whole 30 s is sampled. The control client pings a device the server does not serve and
    must get upstream's warnings (from 3 s) and errors (from 10 s), five objects at once, which
    the server receives as text messages."""
    st = make_stub(robots=3, vrpn_port=0)
    host, port = st.vrpn_endpoint().split(":")
    names = [r.name for r in st.robots]
    served = [UpstreamClient(host, int(port), names, objects=5, recheck=1.0, transport=t)
              for t in ("udp", "tcp")]
    silent = UpstreamClient(host, int(port), ["Tracker0"], objects=5)
    try:
        run_until(served + [silent], lambda: False, timeout=30.0)
        assert st.vrpn.udp_client_count == 1
    finally:
        for c in served + [silent]:
            c.close()
    for c in served:
        assert sum(c.warnings.values()) == 0 and sum(c.errors.values()) == 0
        assert all(c.pongs[n] >= 10 for n in names), c.pongs
        assert max(c.pong_waits) < 3.0
        assert {name for name, _t, _r in c.reports} == set(names)   # the stream went on
    assert silent.warnings["Tracker0"] >= 5 and silent.errors["Tracker0"] >= 5
    assert st.vrpn.client_texts["warning"] == silent.warnings["Tracker0"]
    assert st.vrpn.client_texts["error"] == silent.errors["Tracker0"]
    assert st.vrpn.last_client_text.startswith("No response from server for >= ")
