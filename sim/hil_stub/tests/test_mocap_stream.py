"""The VRPN stream: Motive frame per frames.md, rate, latency, dropouts, noise."""
import math
import statistics
import time

import pytest

from hil_helpers import VrpnProbe
from hil_stub.tracking.streamer import arena_to_motive, motive_to_arena


def test_frame_convention_round_trip():
    pos, quat = arena_to_motive(90.0, 60.0, 0.3, 120, 240, 0.05)
    assert pos == pytest.approx((0.30, 0.05, 0.60)) and quat[0] == quat[2] == 0.0
    assert motive_to_arena(pos, quat, 120, 240) == pytest.approx((90.0, 60.0, 0.3))
    _, q = arena_to_motive(0, 0, math.pi / 2, 120, 240, 0.05)   # facing +z (arena) = -z_m
    fx, fz = 1 - 2 * q[1] ** 2, -2 * q[3] * q[1]                  # rotated +x_m
    assert (fx, fz) == pytest.approx((0.0, -1.0))


def probe_for(st):
    host, port = st.vrpn_endpoint().split(":")
    return VrpnProbe(host, int(port))


def test_rate_and_tracker_names(make_stub):
    st = make_stub(robots=3, time_scale=2.0, vrpn_port=0)
    probe = probe_for(st)
    probe.wait("epuck3")
    n0 = dict(probe.count)
    t0 = st.sim_time()
    time.sleep(1.0)
    dt = st.sim_time() - t0
    for name in ("epuck1", "epuck2", "epuck3"):
        rate = (probe.count[name] - n0[name]) / dt
        assert 85 < rate < 115, (name, rate)
    assert set(probe.names.values()) >= {"epuck1", "epuck2", "epuck3"}
    probe.close()


def test_dropout_latency_and_noise(make_stub):
    from hil_stub.world.loader import default_world
    w = default_world()
    w.mocap.position_noise = 2.0          # mm
    w.mocap.latency_ms = 200.0
    st = make_stub(world=w, vrpn_port=0)
    probe = probe_for(st)
    xs = []
    for _ in range(60):
        pos, _, stamp = probe.wait("epuck1")
        xs.append(pos[0])
    assert 0.001 < statistics.pstdev(xs) < 0.003
    lag = st.mission_time() - stamp
    assert 0.18 < lag < 0.3                # the report describes the pose 200 ms ago
    st.mocap_dropout(1, 0.6)
    time.sleep(0.35)                       # reports already in flight (latency) drain first
    n = probe.count["epuck1"]
    time.sleep(0.3)
    assert probe.count["epuck1"] == n      # not tracked: no reports
    probe.wait("epuck1", 5, timeout=2.0)   # tracked again
    probe.close()
