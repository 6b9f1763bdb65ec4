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
