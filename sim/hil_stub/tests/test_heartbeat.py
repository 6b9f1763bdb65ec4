"""The stub's heartbeat on the Zenoh bus (role hil), on a free loopback port per test. Waits are
on the heartbeats themselves (generous wall deadlines); stamps are checked against the mission
clock, not against how fast they travel."""
import socket
import time

from hil_helpers import WALL_DEADLINE
from mas_protocol import bus, zsession


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def wait_for(cond, what: str):
    end = time.monotonic() + WALL_DEADLINE
    while not cond():
        assert time.monotonic() < end, f"no {what} heartbeat within {WALL_DEADLINE} s"
        time.sleep(0.02)


def test_heartbeats_running_then_degraded_then_stopping(make_stub):
    ep = free_endpoint()
    server = zsession.open_rendezvous(ep)
    got = []
    sub = server.declare_subscriber("mas/heartbeat/hil/0", lambda s: got.append(bus.decode(bytes(s.payload.to_bytes()), "H")))
    try:
        st = make_stub(time_scale=4.0, bus_connect=ep)
        wait_for(lambda: len(got) >= 2, "running")
        assert got[-1].role == bus.ROLE_HIL and got[-1].state == bus.STATE_RUNNING
        assert st.clock.origin <= got[-1].stamp <= st.clock.now()     # stamped in mission time,
        assert got[1].stamp - got[0].stamp >= 0.99                    # 1 Hz on the mission clock
        st.freeze(1)
        wait_for(lambda: got[-1].state == bus.STATE_DEGRADED, "degraded")
        assert got[-1].seq > got[0].seq
        st.stop()
        wait_for(lambda: got[-1].state == bus.STATE_STOPPING, "stopping")
    finally:
        sub.undeclare()
        server.close()
