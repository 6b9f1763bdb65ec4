"""agent_core bindings: the C++ planner, Braitenberg, heading control, hybrid controller and
target detector called from Python with numpy inputs, checked against the thesis's formulas
(the planner against an independent numpy implementation of eq. 4-9)."""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from mas_components import require_module  # noqa: E402

ac = require_module("agent_core")

_NP_PATH = Path(__file__).resolve().parents[2] / "host" / "agent_host" / "bench" / "planner_numpy.py"
_spec = importlib.util.spec_from_file_location("planner_numpy", _NP_PATH)
planner_numpy = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(planner_numpy)


@pytest.mark.parametrize("seed", range(8))
def test_planner_matches_numpy_formula(seed):
    rng = np.random.default_rng(seed)
    occ = rng.choice(np.array([0, 127, 254, 60, 200], np.uint8), size=(60, 90))
    visits = rng.integers(0, 4, occ.shape, dtype=np.uint8)
    x, z = float(rng.uniform(0, 60)), float(rng.uniform(0, 90))
    peers = [(float(rng.uniform(0, 60)), float(rng.uniform(0, 90)), 100.0)]
    pl = ac.PotentialPlanner()
    pl.set_map(occ, visits, coverage_count=2)
    r = pl.plan(ac.Pose2(x, z, 0.0), [ac.Peer(1, ac.Pose2(peers[0][0], peers[0][1]), 100.0)])
    q = planner_numpy.charges(occ, visits, 2)
    np.testing.assert_allclose(pl.charges(), q, rtol=1e-6, atol=1e-7)
    cx, cz = planner_numpy.cell_force(q, x, z)
    ax, az = planner_numpy.agent_force(x, z, peers)
    scale = math.hypot(cx, cz) + 1e-9
    assert abs(r.cell_force.x - cx) < 2e-4 * scale and abs(r.cell_force.z - cz) < 2e-4 * scale
    assert r.agent_force.x == pytest.approx(ax, rel=1e-9) and r.agent_force.z == pytest.approx(az, rel=1e-9)
    assert r.heading == pytest.approx(math.atan2(r.force.z, r.force.x))


def test_planner_input_errors_are_clear():
    pl = ac.PotentialPlanner()
    with pytest.raises(TypeError, match="uint8"):
        pl.set_map(np.full((10, 10), 0.5))  # probabilities, not quantised levels
    with pytest.raises(ValueError, match="2-D"):
        pl.set_map(np.zeros(10, np.uint8))
    with pytest.raises(ValueError, match="shape"):
        pl.set_map(np.zeros((4, 4), np.uint8), np.zeros((4, 5), np.uint8))
    with pytest.raises(ValueError, match="cell_size"):
        pl.set_map(np.zeros((4, 4), np.uint8), cell_size=0.0)
    with pytest.raises(TypeError, match="unknown parameter 'charge_max'"):
        ac.PlannerParams(charge_max=1.0)
    with pytest.raises(ValueError):
        ac.PotentialPlanner(ac.PlannerParams(agent_charge=-1.0))



def test_geodesic_min_fill_from_python():
    # A 2 cm sliver beside the robot and a large unexplored strip far away: with min_fill the
    # strip pulls, not the sliver (geodesic.hpp); the settings are reachable from Python.
    occ = np.zeros((120, 240), np.uint8)
    occ[0:2, 100:140] = 127
    occ[100:120, :] = 127
    pulls = []
    for min_fill in (0.0, 0.3):
        pp = ac.PlannerParams()
        g = pp.geodesic
        g.enabled, g.min_fill, g.fill_radius = True, min_fill, 1
        pp.geodesic = g
        pl = ac.PotentialPlanner(pp)
        pl.set_map(occ)
        pulls.append(pl.plan(ac.Pose2(10.0, 120.0, 0.0), []).cell_force.x)
    assert pulls[0] < 0.0 < pulls[1]
    pp = ac.PlannerParams()
    g = pp.geodesic
    g.min_fill = 2.0
    pp.geodesic = g
    with pytest.raises(ValueError, match="min_fill"):
        ac.PotentialPlanner(pp)

def test_param_defaults_are_the_thesis():
    b = ac.BraitenbergParams()
    assert b.weights[0] == [-1, -1, -0.05, 0.5, -0.5, 0.5, 1, 1]
    assert b.weights[1] == [1, 1, 0.5, -0.5, 0.5, -0.5, -1, -1]
    assert tuple(b.base) == (200, 200) and (b.clamp_min, b.clamp_max) == (-200, 200)
    p = ac.PlannerParams()
    assert (p.agent_charge, p.distance_exponent, p.min_r2, p.cell_force_clamp) == (100.0, 2.0, 1.0, 2.0)
    assert p.charge.curve == ac.ChargeCurve.tent
    h = ac.HeadingControlParams()
    assert h.mode == ac.HeadingMode.bang_bang and h.tolerance == pytest.approx(math.radians(1), abs=1e-4)
    assert ac.ControllerParams().max_pose_age_s == 0.3 and ac.ControllerParams().avoid_hold_steps == 0


def test_braitenberg_and_heading_control():
    assert tuple(ac.braitenberg_speeds([300, 0, 0, 0, 0, 0, 0, 0])) == (-100, 200)
    assert tuple(ac.braitenberg_speeds([0, 0, 0, 0, 0, 0, 0, 100])) == (200, 200)  # below threshold
    assert ac.obstacle_mask([0, 0, 236, 0, 0, 0, 0, 0]) == 0b100
    assert tuple(ac.heading_control(0.5, 0.0)) == (150, 200)
    assert tuple(ac.heading_control(-0.5, 0.0)) == (200, 150)
    assert tuple(ac.heading_control(0.005, 0.0)) == (200, 200)
    spin = ac.HeadingControlParams(spin_above=math.pi / 2)           # beyond the thesis: on the spot
    assert tuple(ac.heading_control(2.0, 0.0, spin)) == (-200, 200)
    assert tuple(ac.heading_control(0.5, 0.0, spin)) == (150, 200)
    hits = ac.proximity_hits(ac.Pose2(60.0, 120.0, 0.0), 0b1)
    assert len(hits) == 1 and (hits[0].row, hits[0].col) == (math.floor(60 + 6.5 * math.cos(math.radians(-17))),
                                                            math.floor(120 + 6.5 * math.sin(math.radians(-17))))


def test_controller_step_from_python():
    occ = np.zeros((120, 240), np.uint8)
    occ[:, 200:] = 127  # unknown at high z: the planner heads toward +z
    c = ac.HybridController()
    out = c.step([0] * 8, ac.Pose2(60.0, 100.0, 0.0), occupancy=occ)
    assert out.mode == ac.Mode.planner and abs(out.heading_cmd - math.pi / 2) < 0.05
    out = c.step([400, 0, 0, 0, 0, 0, 0, 0], ac.Pose2(60.0, 100.0, 0.0))  # keeps the last map
    assert out.mode == ac.Mode.avoid and [o.sensor for o in out.observations] == [1]
    out = c.step([0] * 8, ac.Pose2(60.0, 100.0, 0.0), pose_age_s=0.5)
    assert out.mode == ac.Mode.safety_stop and out.stop_reason == ac.STOP_POSE_STALE
    assert tuple(out.speeds) == (0, 0)
    out = c.step([0] * 8, ac.Pose2(60.0, 100.0, 0.0), run_complete=True)
    assert out.mode == ac.Mode.done and c.done


def test_detector_on_numpy_image():
    img = np.full((40, 40, 3), 150, np.uint8)
    img[8:32, 13:27] = 12  # 14 px wide dark target, centred on column 19.5
    res = ac.detect_targets(img)
    assert len(res.targets) == 1
    t = res.targets[0]
    assert t.width_px == 14
    assert t.range_cm == pytest.approx(0.1133 * 14 ** 2 - 7.9037 * 14 + 177.9)
    assert t.bearing == pytest.approx(math.atan((20 - 20.5) * (0.0113 * t.range_cm + 0.0157) / t.range_cm))
    centre = ac.target_centre(ac.Pose2(10.0, 20.0, 0.0), t)
    assert centre.x == pytest.approx(10 + (t.range_cm + 6) * math.cos(t.bearing))
    assert len(ac.detect_targets(img[:, :, 0]).targets) == 1  # grey works too
    with pytest.raises(TypeError):
        ac.detect_targets(img.astype(np.float32))


def test_named_controllers_and_escape_events():
    """The bindings expose the named configurations and the escape of a robot that stands still."""
    import agent_core as ac
    assert set(ac.CONTROLLER_PRESETS) == {"default", "thesis"}
    thesis = ac.controller_preset("thesis")
    assert not thesis.stuck.enabled and not thesis.planner.charge.visit_gating and thesis.escape_turn_speed == 0
    with pytest.raises(ValueError, match="one of default, thesis"):
        ac.controller_preset("nope")
    occ = np.zeros((120, 240), np.uint8)
    c = ac.HybridController(ac.controller_preset("default"))
    events = []
    for k in range(200):          # pinned at one spot (poses never change) for 20 s
        out = c.step([0] * 8, ac.Pose2(60, 120, 0), occupancy=occ if k == 0 else None, time_s=k * 0.1)
        if out.escape_event is not None:
            events.append(out.escape_event)
    assert events and events[0].start and events[0].trigger & ac.STUCK_NO_DISPLACEMENT
    assert c.escapes == 1 and c.escaping
    assert "no_displacement" in events[0].reason
    still = ac.HybridController(thesis)
    for k in range(200):
        assert still.step([0] * 8, ac.Pose2(60, 120, 0), occupancy=occ if k == 0 else None,
                          time_s=k * 0.1).escape_event is None
