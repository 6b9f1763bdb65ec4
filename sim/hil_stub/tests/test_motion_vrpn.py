"""Wheel speeds move the robot as the VRPN stream (Motive's Y-up frame) shows. Durations are
bracketed in sim time and poses are taken from reports sampled after the event (their VRPN time
is the sample's mission time), so a busy machine changes nothing."""
import math

import pytest

from hil_helpers import VrpnProbe, ask, open_robot
from hil_stub.physics.drive import AXLE, CM_PER_STEP
from hil_stub.tracking.streamer import motive_to_arena


def steps(port) -> tuple[int, int]:
    line = ask(port, b"Q")[0]
    assert line.startswith(b"q,") and line.endswith(b"\r\n"), line
    left, right = line[2:-2].split(b",")
    return int(left), int(right)


def test_distance_after_10_s_matches_the_speed(make_stub):
    st = make_stub(time_scale=5.0, vrpn_port=0)
    host, port_no = st.vrpn_endpoint().split(":")
    probe = VrpnProbe(host, int(port_no))
    port = open_robot(st)
    pos0, quat0, _ = probe.wait_stamp("epuck1", st.mission_time())
    x0, z0, phi0 = motive_to_arena(pos0, quat0, 120, 240)
    spec = st.robot(1).spec.start
    assert math.hypot(x0 - spec[0], z0 - spec[1]) < 0.01 and abs(phi0 - spec[2]) < 1e-3
    assert pos0[2] > 0 and abs(pos0[1] - 0.05) < 1e-9     # near wall (small z) = +z_m side
    assert steps(port) == (0, 0)
    s_a = st.sim_time()
    assert ask(port, b"D,500,500") == [b"d\r\n"]
    s_b = st.sim_time()                                    # the motors started in [s_a, s_b]
    while st.sim_time() - s_b < 10.0:
        st.wait_sim(0.5)
        assert ask(port, b"E") == [b"e,500,500\r\n"]
    s_c = st.sim_time()
    assert ask(port, b"D,0,0") == [b"d\r\n"]
    s_d = st.sim_time()                                    # ... and stopped in [s_c, s_d]
    pos1, quat1, _ = probe.wait_stamp("epuck1", st.mission_time())
    x1, z1, phi1 = motive_to_arena(pos1, quat1, 120, 240)
    left, right = steps(port)
    assert left == right
    assert 500 * (s_c - s_b) - 1 <= left <= 500 * (s_d - s_a) + 1, (left, s_a, s_b, s_c, s_d)
    moved = math.hypot(x1 - x0, z1 - z0)
    assert moved == pytest.approx(left * CM_PER_STEP, rel=0.005)   # what the wheels drove
    assert z1 > z0 and abs(x1 - x0) < 0.05 and abs(phi1 - phi0) < 1e-3   # straight along +z
    assert pos1[2] < pos0[2]                                              # = towards -z_m
    probe.close()
    port.close()


def test_turning_left_rotates_the_quaternion_about_plus_y(make_stub):
    st = make_stub(time_scale=4.0, vrpn_port=0)
    host, port_no = st.vrpn_endpoint().split(":")
    probe = VrpnProbe(host, int(port_no))
    port = open_robot(st)
    _, q0, _ = probe.wait_stamp("epuck1", st.mission_time())
    assert ask(port, b"D,-200,200") == [b"d\r\n"]
    st.wait_sim(1.0)
    ask(port, b"D,0,0")
    _, q1, _ = probe.wait_stamp("epuck1", st.mission_time())
    psi0, psi1 = 2 * math.atan2(q0[1], q0[3]), 2 * math.atan2(q1[1], q1[3])
    turned = (psi1 - psi0) % (2 * math.pi)                   # left = positive about +y
    left, right = steps(port)
    assert left == -right and right >= 200 * 1.0 - 1         # at least the 1 s asked for
    expected = (right - left) * CM_PER_STEP / AXLE % (2 * math.pi)
    assert q1[0] == 0 and q1[2] == 0 and turned == pytest.approx(expected, abs=0.01)
    probe.close()
    port.close()


def test_systematic_odometry_error_bends_a_straight_command(make_stub):
    from hil_stub.world.loader import default_world
    w = default_world()
    w.odometry.dR, w.odometry.dL = 1.03, 0.97       # right wheel covers more per step
    st = make_stub(world=w, time_scale=4.0, vrpn_port=0)
    host, port_no = st.vrpn_endpoint().split(":")
    probe = VrpnProbe(host, int(port_no))
    port = open_robot(st)
    _, q0, _ = probe.wait_stamp("epuck1", st.mission_time())
    assert ask(port, b"D,400,400") == [b"d\r\n"]
    st.wait_sim(1.5)
    ask(port, b"D,0,0")
    _, q1, _ = probe.wait_stamp("epuck1", st.mission_time())
    turned = 2 * math.atan2(q1[1], q1[3]) - 2 * math.atan2(q0[1], q0[3])
    steps = st.robot(1).fw.steps()
    expected = (1.03 - 0.97) * steps[0] * CM_PER_STEP / 5.3     # eq. 2-8 with equal step counts
    assert steps[0] == steps[1] and turned == pytest.approx(expected, rel=0.05) and turned > 0.05
    probe.close()
    port.close()
