"""Map accuracy against the world's geometry (batch_sim.map_accuracy): occupied floor far from
every obstacle and free cells inside one are counted; a mission can hand back its final map."""
import os

import numpy as np
import pytest

from mas_components import require_module  # noqa: E402

agent_core = require_module("agent_core")

from batch_sim import map_accuracy  # noqa: E402
from batch_sim.mission import MissionSpec, run_mission  # noqa: E402
from hil_stub.world import model as m  # noqa: E402
from hil_stub.world.loader import load_world  # noqa: E402

SMALL = os.path.join(os.path.dirname(__file__), "..", "..", "..", "tests", "e2e", "small_world.toml")


def _world_with_a_wall():
    w = load_world(SMALL)
    w.arena = m.Arena(width=60.0, length=80.0)
    w.boxes, w.cylinders = [], []
    w.walls = [m.Wall(a=(30.0, 20.0), b=(30.0, 60.0), thickness=2.0)]
    return w


def test_floor_marked_occupied_and_holes_in_walls_are_counted():
    w = _world_with_a_wall()
    p = np.full((60, 80), 0.5)
    p[:, :10] = 0.1                       # explored floor
    p[31, 20:60] = 0.9                    # a hit line 1.5 cm beside the wall: true
    p[10:15, 40:45] = 0.95                # a filled blob 15 cm from everything: 25 floor cells
    p[29:31, 30:35] = 0.1                 # cells inside the 2 cm wall marked free: 10 holes
    acc = map_accuracy.score(p, w, margin_cm=3.0)
    assert acc.cells == 4800 and acc.occupied == 40 + 25
    assert acc.false_occupied == 25
    assert acc.false_free == 10
    assert acc.explored == 600 + 40 + 25 + 10
    assert acc.false_occupied_share == pytest.approx(25 / acc.explored)
    # A margin wider than the blob's distance to the arena edge (11 to 15 cm) forgives it.
    assert map_accuracy.score(p, w, margin_cm=15.0).false_occupied == 0
    assert map_accuracy.score(p, w, margin_cm=14.0).false_occupied == 5


def test_bad_planes_and_margins_are_refused():
    w = _world_with_a_wall()
    with pytest.raises(ValueError, match="does not cover"):
        map_accuracy.score(np.full((30, 80), 0.5), w)
    with pytest.raises(ValueError, match="finite"):
        map_accuracy.score(np.full((60, 80), np.nan), w)
    with pytest.raises(ValueError, match="margin"):
        map_accuracy.score(np.full((60, 80), 0.5), w, margin_cm=-1.0)


def test_a_mission_keeps_its_final_map_only_when_asked():
    spec = dict(world=load_world(SMALL), robots=1, seed=3, completion=0.5, time_limit_s=20.0, camera=False)
    assert run_mission(MissionSpec(**spec)).final_p is None
    r = run_mission(MissionSpec(**spec, keep_map=True))
    w = load_world(SMALL)
    assert r.final_p.shape == (int(w.arena.width), int(w.arena.length))
    acc = map_accuracy.score(r.final_p, w)
    assert acc.explored > 0 and acc.explored / acc.cells == pytest.approx(r.explored_fraction, abs=0.02)
