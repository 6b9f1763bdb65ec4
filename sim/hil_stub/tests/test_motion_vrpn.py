"""Wheel speeds move the robot as the VRPN stream (Motive's Y-up frame) shows."""
import math

import pytest

from hil_helpers import VrpnProbe, ask, open_robot
from hil_stub.physics.drive import CM_PER_STEP
from hil_stub.tracking.streamer import motive_to_arena


def test_distance_after_10_s_matches_the_speed(make_stub):
    st = make_stub(time_scale=5.0, vrpn_port=0)
    host, port_no = st.vrpn_endpoint().split(":")
    probe = VrpnProbe(host, int(port_no))
    port = open_robot(st)
    pos0, quat0, _ = probe.wait("epuck1", 3)
    x0, z0, phi0 = motive_to_arena(pos0, quat0, 120, 240)
    spec = st.robot(1).spec.start
    assert math.hypot(x0 - spec[0], z0 - spec[1]) < 0.01 and abs(phi0 - spec[2]) < 1e-3
    assert pos0[2] > 0 and abs(pos0[1] - 0.05) < 1e-9     # near wall (small z) = +z_m side
    assert ask(port, b"D,500,500") == [b"d\r\n"]
    t_start = st.sim_time()
    while st.sim_time() - t_start < 10.0:
        st.wait_sim(0.5)
        assert ask(port, b"E") == [b"e,500,500\r\n"]   # polling keeps the command watchdog fed
    assert ask(port, b"D,0,0") == [b"d\r\n"]
    t_run = st.sim_time() - t_start
    st.wait_sim(0.1)
    pos1, quat1, _ = probe.wait("epuck1", 2)
    x1, z1, phi1 = motive_to_arena(pos1, quat1, 120, 240)
    moved = math.hypot(x1 - x0, z1 - z0)
    ideal = 500 * t_run * CM_PER_STEP
    assert abs(moved - ideal) / ideal < 0.02, (moved, ideal)
    assert z1 > z0 and abs(x1 - x0) < 0.05 and abs(phi1 - phi0) < 1e-3   # straight along +z
    assert pos1[2] < pos0[2]                                              # = towards -z_m
    probe.close()
    port.close()


def test_turning_left_rotates_the_quaternion_about_plus_y(make_stub):
    st = make_stub(time_scale=4.0, vrpn_port=0)
    host, port_no = st.vrpn_endpoint().split(":")
    probe = VrpnProbe(host, int(port_no))
    port = open_robot(st)
    _, q0, _ = probe.wait("epuck1")
    assert ask(port, b"D,-200,200") == [b"d\r\n"]
    st.wait_sim(1.0)
    ask(port, b"D,0,0")
    st.wait_sim(0.1)
    _, q1, _ = probe.wait("epuck1", 2)
    psi0, psi1 = 2 * math.atan2(q0[1], q0[3]), 2 * math.atan2(q1[1], q1[3])
    assert q1[0] == 0 and q1[2] == 0 and psi1 > psi0 + 0.8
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
    _, q0, _ = probe.wait("epuck1")
    assert ask(port, b"D,400,400") == [b"d\r\n"]
    st.wait_sim(1.5)
    ask(port, b"D,0,0")
    st.wait_sim(0.1)
    _, q1, _ = probe.wait("epuck1", 2)
    turned = 2 * math.atan2(q1[1], q1[3]) - 2 * math.atan2(q0[1], q0[3])
    steps = st.robot(1).fw.steps()
    expected = (1.03 - 0.97) * steps[0] * CM_PER_STEP / 5.3     # eq. 2-8 with equal step counts
    assert steps[0] == steps[1] and turned == pytest.approx(expected, rel=0.05) and turned > 0.05
    probe.close()
    port.close()
