"""The map engine's step: order of updates, stale and untracked poses, out-of-arena entries,
fill period and completion (the in-process API the batch simulator uses)."""
import numpy as np

from state_server import config
from state_server.engine import MapEngine
from state_server.update import SENSOR_PROX


def test_step_applies_footprint_then_hits(cfg):
    e = MapEngine(cfg)
    e.set_pose(1, 60.5, 120.5, 0.0, True, stamp=0.0)
    assert e.queue_observation(1, [(SENSOR_PROX, 60.5, 120.5)]) == []
    r = e.step(now=0.05)
    # Footprint first (0.5 - 0.01), then the hit (+0.1): Appendix B's order.
    assert np.isclose(e.grid.p[60, 120], 0.59)
    assert r.footprints == 1 and r.observations == 1 and r.step == 1
    assert e.detections[1].prox == 1


def test_stale_and_untracked_poses_get_no_footprint(cfg):
    e = MapEngine(cfg)
    e.set_pose(1, 10, 10, 0, True, stamp=0.0)
    e.set_pose(2, 50, 50, 0, True, stamp=0.0)
    e.set_pose(2, 50, 50, 0, False, stamp=0.1)
    assert e.footprint_poses(now=0.5) == [(1, 10, 10)]
    assert e.footprint_poses(now=0.5 + cfg.server.pose_timeout_s) == []


def test_out_of_arena_entries_are_rejected_individually(cfg):
    e = MapEngine(cfg)
    rej = e.queue_observation(3, [(SENSOR_PROX, 10, 10), (SENSOR_PROX, -1, 5),
                                  (SENSOR_PROX, 120.0, 5), (9, 5, 5)])
    assert rej == ["out_of_arena", "out_of_arena", "bad_value"]
    e.step(poses=[])
    assert np.isclose(e.grid.p[10, 10], 0.6) and np.count_nonzero(e.grid.p != 0.5) == 1


def test_fill_runs_every_n_steps(cfg):
    e = MapEngine(cfg)
    e.grid.p[:] = 0.1
    e.grid.p[40:51, 60:77] = 0.5
    e.grid.p[40, 60] = 0.9
    fills = [e.step(poses=[]).fill for _ in range(20)]
    assert [i + 1 for i, f in enumerate(fills) if f is not None] == [10, 20]
    assert fills[9].filled == 1 and np.all(e.grid.p[40:51, 60:77] == 1.0)


def test_completion_fires_once_when_threshold_is_exceeded():
    c = config.from_dict({"arena": {"width_cm": 20, "length_cm": 20}, "fill": {"enabled": False}})
    e = MapEngine(c)
    done = []
    for k in range(60):
        done.append(e.step(poses=[(1, 10.0, 10.0)]).completed_now)
    # 13 x 13 of 400 cells = 42 %: never complete with one parked robot.
    assert not any(done)
    e2 = MapEngine(c)
    for k in range(400):
        x, z = 3 + (k * 7) % 15, 3 + (k * 11) % 15
        if e2.step(poses=[(1, float(x), float(z))]).completed_now:
            break
    assert e2.completed_step == k + 1 and e2.explored > 300


def test_state_round_trip(cfg):
    e = MapEngine(cfg)
    e.queue_observation(2, [(SENSOR_PROX, 5, 5)])
    for _ in range(3):
        e.step(poses=[(2, 30.0, 30.0)])
    f = MapEngine(cfg)
    f.load_state(e.state_arrays())
    assert np.array_equal(f.grid.p, e.grid.p) and np.array_equal(f.grid.visits, e.grid.visits)
    assert f.step_count == 3 and f.detections[2].prox == 1
