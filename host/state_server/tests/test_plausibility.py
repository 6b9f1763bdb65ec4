"""The bounds of state_server.plausibility on their own: in mission seconds, so a robot at any
time scale gets the same allowance per mission second."""
from __future__ import annotations

from state_server import config
from state_server.plausibility import HISTORY_S, POSE_RESYNC_AFTER, Plausibility
from state_server.update import SENSOR_CAMERA, SENSOR_FREE, SENSOR_PROX


def _p(**server) -> Plausibility:
    return Plausibility(config.from_dict({"server": server}).server)


def test_pose_may_move_max_speed_times_mission_time_plus_slack():
    p = _p()
    assert p.pose(1, 30.0, 30.0, now=100.0) is None
    assert p.pose(1, 30.0 + 13.0 * 2 + 9.0, 30.0, now=102.0) is None      # 2 s at 13 cm/s + slack
    assert p.pose(1, 30.0 + 13.0 * 2 + 9.0 + 25.0, 30.0, now=102.1) == "implausible_pose"
    assert p.pose(2, 0.0, 0.0, now=0.0) is None                          # robots are apart


def test_a_carried_robot_is_re_anchored_after_consistent_poses_and_a_lone_forgery_is_not():
    p = _p()
    p.pose(1, 30.0, 30.0, now=0.0)
    for k in range(POSE_RESYNC_AFTER - 1):
        assert p.pose(1, 100.0, 200.0 + 0.1 * k, now=0.01 * (k + 1)) == "implausible_pose"
    assert p.pose(1, 100.0, 200.5, now=0.05) is None and p.pose_resyncs == 1
    q = _p()
    q.pose(1, 30.0, 30.0, now=0.0)
    for k in range(3 * POSE_RESYNC_AFTER):   # forged poses far off, between real ones
        assert q.pose(1, 100.0, 200.0, now=0.02 * k + 0.01) == "implausible_pose"
        assert q.pose(1, 30.0, 30.0, now=0.02 * k + 0.02) is None
    assert q.pose_resyncs == 0


def test_entries_are_judged_against_the_pose_nearest_their_stamp():
    p = _p()
    for k in range(21):                                  # 13 cm/s along z for 2 s
        p.pose(1, 30.0, 30.0 + 1.3 * k, now=10.0 + 0.1 * k)
    assert p.entry(1, SENSOR_PROX, 36.5, 30.0, stamp=10.0, now=12.0) is None
    # At its stamp the robot was at z 30: a hit at z 56 is beyond IR reach then (it is at 56 now).
    assert p.entry(1, SENSOR_PROX, 30.0, 60.0, stamp=10.0, now=12.0) == "implausible_range"
    assert p.entry(1, SENSOR_PROX, 30.0, 60.0, stamp=12.0, now=12.0) is None
    assert p.entry(1, SENSOR_CAMERA, 30.0, 56.0 + 125.0, stamp=12.0, now=12.0) is None
    assert p.entry(1, SENSOR_CAMERA, 30.0, 56.0 + 150.0, stamp=12.0, now=12.0) == "implausible_range"
    assert p.entry(1, SENSOR_FREE, 30.0, 56.0 + 150.0, stamp=12.0, now=12.0) == "implausible_range"
    # Later than the newest pose: the robot may have gone on since, for stale_drive_s (1 s) at
    # most (its agent stops it when its pose goes stale): 12 + 13 + 10 cm.
    assert p.entry(1, SENSOR_PROX, 30.0, 56.0 + 34.0, stamp=14.0, now=14.0) is None
    assert p.entry(1, SENSOR_PROX, 30.0, 56.0 + 40.0, stamp=14.0, now=14.0) == "implausible_range"
    assert p.entry(9, SENSOR_CAMERA, 500.0, 500.0, stamp=12.0, now=12.0) is None   # no pose: not judged


def test_a_forged_stamp_widens_the_bound_by_at_most_the_history():
    p = _p()
    p.pose(1, 30.0, 30.0, now=100.0)
    far = 30.0 + 120.0 + 10.0 + 13.0 * HISTORY_S + 1.0
    for stamp in (-1e9, 100.0 - 3600.0, 100.0 + 3600.0, float("nan")):
        assert p.entry(1, SENSOR_CAMERA, 30.0, far, stamp=stamp, now=100.0) == "implausible_range"


def test_the_checks_can_be_switched_off():
    p = _p(check_plausibility=False)
    p.pose(1, 0.0, 0.0, now=0.0)
    assert p.pose(1, 100.0, 200.0, now=0.0) is None
    assert p.entry(1, SENSOR_PROX, 100.0, 200.0, stamp=0.0, now=0.0) is None


def test_bad_bounds_are_config_errors():
    import pytest
    for key, v in (("max_speed_cm_s", 0.0), ("camera_range_cm", -1.0), ("pose_slack_cm", -0.5),
                   ("proximity_range_cm", float("inf")), ("stale_drive_s", 0.0)):
        with pytest.raises(config.ConfigError, match=key):
            config.from_dict({"server": {key: v}})


def test_a_forged_far_target_during_a_long_dropout_is_refused():
    """The soak: poses stopped for 6 s (a mocap dropout); a forged camera target 170 cm from the
    robot was taken, the bound having grown by 13 cm/s meanwhile."""
    p = _p()
    p.pose(1, 30.0, 30.0, now=100.0)
    assert p.entry(1, SENSOR_CAMERA, 30.0, 200.0, stamp=106.0, now=106.0) == "implausible_range"
    assert p.entry(1, SENSOR_CAMERA, 30.0, 170.0, stamp=106.0, now=106.0) is None     # 120 + 13 + 10
    q = _p(stale_drive_s=10.0)                           # agents allowed to drive longer on old poses
    assert q.pose(1, 30.0, 30.0, now=100.0) is None
    assert q.entry(1, SENSOR_CAMERA, 30.0, 200.0, stamp=106.0, now=106.0) is None
