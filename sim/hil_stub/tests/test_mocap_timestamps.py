"""Mocap times are never in the future. The world steps, then waits for the mission clock, so a
pose is computed up to one physics step before its time; the sinks hold each frame until the
mission clock reaches its stamp, and VRPN times are truncated to the microsecond."""
import random
import time

import pytest
from mas_protocol.clock import MissionClock

from hil_stub.mocap import VrpnServer
from hil_stub.mocap.vrpn_server import HEADER, frame
from hil_stub.tracking.sinks import AsyncSink, Hold, VrpnSink
from mocap_helpers import run_until, wire
from upstream_vrpn_client import UpstreamClient


def test_vrpn_times_are_truncated_never_rounded_up():
    rnd = random.Random(4)
    times = [1.7e9 + k + 0.9999996 for k in range(5)] + [1234.5, 0.0000004, 7.0]
    times += [rnd.uniform(1.6e9, 1.9e9) for _ in range(2000)]
    for t in times:
        _l, sec, usec, *_ = HEADER.unpack_from(frame(1, 2, b"", t))
        assert 0 <= usec < 1_000_000
        back = sec + usec * 1e-6
        assert back <= t and t - back < 1.01e-6, (t, sec, usec)


def test_hold_waits_for_the_mission_clock_and_clamps_nonsense():
    clock = MissionClock(scale=4.0)
    hold = Hold(clock)
    ahead = clock.now() + 0.02
    assert hold.until(ahead) == ahead and clock.now() >= ahead and hold.held == 1
    past = clock.now() - 1.0
    assert hold.until(past) == past and hold.held == 1          # already due: no wait
    t0 = time.monotonic()
    sent = hold.until(clock.now() + 3600.0)                     # a caller bug: not an hour's wait
    assert time.monotonic() - t0 < 0.5 and sent <= clock.now() and hold.clamped == 1


@pytest.mark.parametrize("scale", [1.0, 3.0])
def test_no_vrpn_report_is_later_than_its_receipt(make_stub, scale):
    """The world's poses through the HIL VRPN server, read by an upstream-style client whose
    receive time is the mission clock (the stub's, shared by every process of a mission)."""
    st = make_stub(robots=3, time_scale=scale)
    with VrpnServer(port=0) as server:
        sink = AsyncSink(VrpnSink(server, clock=st.clock))
        wire(st, sink)
        c = UpstreamClient("127.0.0.1", server.port, [], objects=0, now=st.clock.now)
        try:
            assert run_until([c], lambda: len(c.reports) >= 900, timeout=30.0)
        finally:
            c.close()
            sink.stop()
    late = [(t, r) for _n, t, r in c.reports if t > r]
    assert not late, f"{len(late)} of {len(c.reports)} reports ahead, by up to {max(t - r for t, r in late):.6f} s"
    assert sink.sink.hold.clamped == 0
    # the stamps are still the poses' times: 100 Hz on the mission clock, per body
    times = sorted(t for n, t, _r in c.reports if n == "epuck1")
    steps = [b - a for a, b in zip(times, times[1:])]
    assert sorted(steps)[len(steps) // 2] == pytest.approx(0.01, abs=2e-6)

