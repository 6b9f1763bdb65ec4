"""The stub's heartbeat on the Zenoh bus (role hil), on a free loopback port per test."""
import socket
import time

from mas_protocol import bus, zsession


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def test_heartbeats_running_then_degraded_then_stopping(make_stub):
    ep = free_endpoint()
    server = zsession.open_rendezvous(ep)
    got = []
    sub = server.declare_subscriber("mas/heartbeat/hil/0", lambda s: got.append(bus.decode(bytes(s.payload.to_bytes()), "H")))
    try:
        st = make_stub(time_scale=4.0, bus_connect=ep)
        end = time.monotonic() + 5
        while len(got) < 2 and time.monotonic() < end:
            time.sleep(0.02)
        assert got and got[-1].role == bus.ROLE_HIL and got[-1].state == bus.STATE_RUNNING
        assert abs(got[-1].stamp - st.clock.now()) < 2.0
        st.freeze(1)
        n = len(got)
        while len(got) < n + 2 and time.monotonic() < end + 3:
            time.sleep(0.02)
        assert got[-1].state == bus.STATE_DEGRADED and got[-1].seq > got[0].seq
        st.stop()
        time.sleep(0.3)
        assert got[-1].state == bus.STATE_STOPPING
    finally:
        sub.undeclare()
        server.close()
