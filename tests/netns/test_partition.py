"""A robot host cut off the network (docs/multi-machine.md, "Partitions"): its robot stops
within the documented bound, in mission time, while the other robot carries on; when the link
heals, the robot drives again. The cut is the host's cable pulled (its veth down on the bridge)."""
import pytest

from netns_mission import moved, stopped

# safety.max_pose_age_s (0.3 s) + two control steps at 10 Hz (the step that sees the stale pose,
# and the poll that carries the zero speeds out) + one link round trip: README "Several machines".
STOP_BOUND_S = 0.6
# Mission s: longer than Zenoh's 10 s lease (the sessions close and must be made again) and than
# the 10 s after which the clock offset is unknown (bus.md, "Clock offset").
PARTITION_S = 12.0


@pytest.mark.slow
def test_a_partitioned_host_stops_its_robot_and_rejoins(spread):
    m = spread()
    m.wait_until(lambda st: all(not stopped(m.robot(st, r)) for r in (1, 2)), "both robots driving", sim_s=30)
    m.net.partition("r1")
    cut = m.status()
    st, _ = m.wait_until(lambda st: stopped(m.robot(st, 1)), "robot 1 stops", sim_s=5)
    took = st["sim_time"] - cut["sim_time"]
    assert took <= STOP_BOUND_S, f"robot 1 stopped {took:.2f} s after the cut"
    st_end, _ = m.wait_until(lambda s: s["sim_time"] >= cut["sim_time"] + PARTITION_S, "partition", sim_s=PARTITION_S + 5)
    # It stays stopped (the last speeds the firmware runs are zero, it has not moved), and the
    # other robot, whose host is still connected, explores on.
    assert stopped(m.robot(st_end, 1))
    assert moved(m.robot(st, 1), m.robot(st_end, 1)) < 1.0
    d2 = moved(m.robot(cut, 2), m.robot(st_end, 2))
    assert d2 > 3.0, f"robot 2 moved only {d2:.1f} cm during the partition"
    # The agent host said that it lost the state server's clock.
    assert m.wait_log(1, r"warning: clock offset to the state server unknown", sim_s=2)
    m.net.heal("r1")
    healed = m.status()
    back, _ = m.wait_until(lambda s: moved(m.robot(healed, 1), m.robot(s, 1)) > 2.0,
                           "robot 1 drives again after the link heals", sim_s=20)
    assert m.agents[1].alive() and m.agents[2].alive()
    assert m.wait_log(1, r"clock offset to the state server: .* corrected", sim_s=5)
    print(f"stopped {took:.2f} s after the cut; drove again {back['sim_time'] - healed['sim_time']:.1f} s "
          f"after the link healed")
