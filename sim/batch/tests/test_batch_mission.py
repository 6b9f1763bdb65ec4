"""The batch simulator runs the real controller, world models and map engine in lockstep:
deterministic for a seed, and a small arena gets explored."""
import os

import pytest

from mas_components import require_module  # noqa: E402

agent_core = require_module("agent_core")

from batch_sim.mission import MissionSpec, run_mission  # noqa: E402
from hil_stub.world.loader import load_world  # noqa: E402

SMALL = os.path.join(os.path.dirname(__file__), "..", "..", "..", "tests", "e2e", "small_world.toml")


def _spec(**kw):
    base = dict(world=load_world(SMALL), robots=2, seed=3, completion=0.5, time_limit_s=60.0, camera=False)
    base.update(kw)
    return MissionSpec(**base)


def test_same_seed_same_result():
    a, b = run_mission(_spec()), run_mission(_spec())
    assert a.explored_curve == b.explored_curve
    assert a.dist_left_cm == b.dist_left_cm and a.prox_detections == b.prox_detections


def test_two_robots_explore_the_small_arena():
    r = run_mission(_spec(time_limit_s=600.0))
    assert r.completed, f"explored only {r.explored_fraction:.2f}"
    assert r.explored_fraction > 0.5
    assert all(d > 50 for d in r.dist_left_cm)      # both robots drove
    assert r.prox_detections > 0                   # walls and the box were sensed


def test_unknown_controller_parameter_is_named():
    with pytest.raises(KeyError, match="planner.charge.q_maxx"):
        run_mission(_spec(controller={"planner.charge.q_maxx": 1.0}))


def test_a_robot_whose_agent_starts_late_stands_until_then():
    # As in the full stack, where the agent hosts start one after another (each after its IR
    # calibration): robot 2 stands at its start pose for its first 5 s, seen by the map.
    a = run_mission(_spec(time_limit_s=10.0, camera=True, camera_every=4))
    late = run_mission(_spec(time_limit_s=10.0, camera=True, camera_every=4, start_s=(0.0, 5.3)))
    assert late.dist_left_cm[0] > 0 and 0 < late.dist_left_cm[1] < 0.6 * a.dist_left_cm[1]
    assert late.camera_frames[1] < a.camera_frames[1] and late.camera_frames[0] == a.camera_frames[0]
    with pytest.raises(ValueError, match="start_s"):
        run_mission(_spec(start_s=(-1.0,)))


def test_a_late_start_off_the_step_grid_runs_past_the_stuck_window():
    # Each controller's clock starts at 0 with its agent: a first step at 5.3 s once crashed
    # agent_core's stuck detector when its 60 s window first filled (float rounding).
    from hil_stub.world.loader import default_world
    r = run_mission(MissionSpec(world=default_world(), robots=3, seed=1, time_limit_s=70.0, camera=True,
                                camera_every=4.305, camera_delay_steps=6.83, start_s=(0.0, 5.3, 0.0)))
    assert r.steps == 700
