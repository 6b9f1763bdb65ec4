"""Named controllers, escapes and the [detector] settings in the batch: a single robot in a
corridor arena completes with the default controller where the thesis's stays trapped; the
detector overrides reach the camera pipeline; escapes are counted in the mission result."""
import os

import pytest

from mas_components import require_module  # noqa: E402

agent_core = require_module("agent_core")

from batch_sim.mission import MissionSpec, controller_params, detector_params, run_mission  # noqa: E402
from hil_stub.world import layouts  # noqa: E402
from hil_stub.world.loader import load_world  # noqa: E402

THESIS = os.path.join(os.path.dirname(__file__), "..", "..", "hil_stub", "worlds", "thesis_arena.toml")
T_STAR_1 = 649.0      # s, ideal sweep of the thesis arena by one robot (13 cm footprint, base speed)


def test_named_controllers():
    p = controller_params({"controller": "thesis"}, 120, 240, 1.0)
    assert not p.stuck.enabled and p.escape_turn_speed == 0 and not p.planner.charge.visit_gating
    d = controller_params({}, 120, 240, 1.0)
    assert d.stuck.enabled and d.escape_turn_speed > 0
    q = controller_params({"controller": "thesis", "stuck.enabled": True}, 120, 240, 1.0)
    assert q.stuck.enabled and q.escape_turn_speed == 0          # overrides modify the named one
    with pytest.raises(ValueError, match="unknown controller 'thesys'"):
        controller_params({"controller": "thesys"}, 120, 240, 1.0)


def test_frontier_goal_settings_pass_through():
    # The default plans with the frontier goal around known walls, the thesis without it; the
    # settings are batch overrides like every other, and bad values are refused.
    d = controller_params({}, 120, 240, 1.0)
    assert d.planner.geodesic.enabled and d.planner.geodesic.goal_force > 0 and d.planner.geodesic.switch_cm > 0
    t = controller_params({"controller": "thesis"}, 120, 240, 1.0)
    assert not t.planner.geodesic.enabled and t.planner.geodesic.goal_force == 0
    o = controller_params({"planner.geodesic.goal_force": 50.0, "planner.geodesic.goal_turn_cm": 0.0,
                           "heading.spin_above": 1.5, "heading.spin_speed": 300}, 120, 240, 1.0)
    assert o.planner.geodesic.goal_force == 50.0 and o.planner.geodesic.goal_turn_cm == 0.0
    assert o.heading.spin_above == 1.5 and o.heading.spin_speed == 300
    with pytest.raises(ValueError, match="goal_force"):
        controller_params({"planner.geodesic.goal_force": -1.0}, 120, 240, 1.0)
    with pytest.raises(KeyError, match="goal_forse"):
        controller_params({"planner.geodesic.goal_forse": 1.0}, 120, 240, 1.0)


def test_switch_hysteresis_settings_pass_through():
    # The switch's hysteresis (geodesic.hold_s, release_cm) is a batch override like the other
    # frontier goal settings; it reaches the controller, and bad values are refused by name.
    d = controller_params({}, 120, 240, 1.0)
    assert d.planner.geodesic.hold_s >= 0 and d.planner.geodesic.release_cm >= 0
    o = controller_params({"planner.geodesic.hold_s": 3.0, "planner.geodesic.release_cm": 40.0}, 120, 240, 1.0)
    assert o.planner.geodesic.hold_s == 3.0 and o.planner.geodesic.release_cm == 40.0
    ctl = agent_core.HybridController(o)
    assert ctl.params.planner.geodesic.hold_s == 3.0 and ctl.params.planner.geodesic.release_cm == 40.0
    with pytest.raises(ValueError, match="hold_s"):
        controller_params({"planner.geodesic.hold_s": -1.0}, 120, 240, 1.0)
    with pytest.raises(ValueError, match="release_cm"):
        controller_params({"planner.geodesic.release_cm": 10.0}, 120, 240, 1.0)  # below switch_cm 20
    with pytest.raises(KeyError, match="hold_secs"):
        controller_params({"planner.geodesic.hold_secs": 1.0}, 120, 240, 1.0)
    # ... and so are giving up goal areas and the straight pull when no goal is reachable.
    g = controller_params({"planner.geodesic.give_up_s": 20.0, "planner.geodesic.ban_s": 90.0,
                           "planner.geodesic.no_goal_sum": True}, 120, 240, 1.0).planner.geodesic
    assert (g.give_up_s, g.ban_s, g.no_goal_sum) == (20.0, 90.0, True)
    with pytest.raises(ValueError, match="give_up_radius_cm"):
        controller_params({"planner.geodesic.give_up_radius_cm": 0.0}, 120, 240, 1.0)


def test_detector_overrides_are_honoured_and_checked():
    assert detector_params({"detector.min_width_px": 25.0}).min_width_px == 25.0
    with pytest.raises(KeyError, match="detector.min_widht_px"):
        detector_params({"detector.min_widht_px": 25.0})
    spec = dict(world=load_world(THESIS), robots=1, seed=2, time_limit_s=240.0, camera=True, camera_every=2)
    seen = run_mission(MissionSpec(**spec))
    blind = run_mission(MissionSpec(**spec, controller={"detector.min_dark_blob_px": 65025}))
    assert seen.image_detections > 0, "no target seen in 240 s: pick another seed"
    assert blind.image_detections == 0


@pytest.mark.slow
def test_single_robot_completes_a_corridor_arena_where_the_thesis_controller_does_not():
    world = layouts.generate("corridors", 1).world
    spec = dict(world=world, robots=1, seed=1, time_limit_s=3 * T_STAR_1, camera=False)
    thesis = run_mission(MissionSpec(**spec, controller={"controller": "thesis"}))
    default = run_mission(MissionSpec(**spec))
    assert not thesis.completed and thesis.explored_fraction < 0.7
    assert thesis.escapes == [0]
    assert default.completed, f"default explored only {default.explored_fraction:.2f}"
    assert default.total_escapes >= 1
    starts = [e for e in default.escape_events if e["start"]]
    assert len(starts) == default.total_escapes and "stuck" in starts[0]["reason"]


def test_a_studys_run_files_hold_every_escape_with_its_place(tmp_path):
    """`epuck-mas batch` keeps each run's escapes in runs/<key>.json (not only their count), so a
    run that did not complete can be read back: where each robot was stuck, by which criterion,
    and when its escape ended."""
    import argparse
    import json

    from batch_sim.__main__ import add_arguments, run
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    out = tmp_path / "s"
    assert run(ap.parse_args(["--layouts", "corridors:5", "--robots", "4", "--seeds", "1", "--time-limit", "80",
                              "--no-camera", "--workers", "1", "--out", str(out)])) == 0
    rows = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")]
    assert len(rows) == 5
    for row in rows:
        events = row["escape_events"]
        starts = [e for e in events if e["start"]]
        assert len(starts) == row["escapes"]
        for e in events:
            assert 0 <= e["x_cm"] <= 120 and 0 <= e["z_cm"] <= 240 and 1 <= e["robot_id"] <= 4
            assert 0 <= e["t"] <= 80
        for e in starts:
            assert e["trigger"] != 0 and e["side"] in (-1, 1) and "stuck" in e["reason"]
        for rid in {e["robot_id"] for e in events}:       # a robot's events alternate start, end
            mine = [e["start"] for e in sorted(events, key=lambda e: e["t"]) if e["robot_id"] == rid]
            assert mine[::2] == [True] * len(mine[::2]) and not any(mine[1::2])
    assert sum(r["escapes"] for r in rows) >= 2, "no escape in 80 s: pick other layouts"
    with open(out / "runs.csv", encoding="utf-8") as f:
        assert "escape_events" not in f.readline()              # the table keeps the count only
