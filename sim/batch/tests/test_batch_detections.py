"""Lost and late camera detections as batch experiments: --detection-drop loses a share of the
frames' detections, --detection-delay hands them to the controller late; bad values are refused,
and studies that set neither keep their run keys (they still resume)."""
import argparse
import hashlib
import json
import os

import pytest

from mas_components import require_module  # noqa: E402

require_module("agent_core")

from batch_sim.__main__ import add_arguments, run  # noqa: E402
from batch_sim.mission import MissionSpec, run_mission  # noqa: E402
from batch_sim.study import Study, WorldRef, jobs  # noqa: E402
from hil_stub.world.loader import load_world  # noqa: E402

THESIS = os.path.join(os.path.dirname(__file__), "..", "..", "hil_stub", "worlds", "thesis_arena.toml")


def test_dropped_detections_never_reach_the_map_and_late_ones_still_do():
    spec = dict(world=load_world(THESIS), robots=1, seed=2, time_limit_s=240.0, camera=True, camera_every=2)
    seen = run_mission(MissionSpec(**spec))
    dropped = run_mission(MissionSpec(**spec, detection_drop=1.0))
    late = run_mission(MissionSpec(**spec, camera_delay_steps=3))
    assert seen.image_detections > 0, "no target seen in 240 s: pick another seed"
    assert dropped.image_detections == 0 and dropped.prox_detections > 0
    assert late.image_detections > 0
    with pytest.raises(ValueError, match="detection_drop"):
        run_mission(MissionSpec(**spec, detection_drop=1.5))


def test_studies_without_them_keep_their_keys_and_with_them_get_new_ones(tmp_path):
    (tmp_path / "w.toml").write_text("")
    w = WorldRef("w", "w", "w.toml", "0" * 64)
    base = Study(worlds=[w], robots=[1], seeds=[1])
    keys = [j.key for j in jobs(base, str(tmp_path))]
    ident = {"world_sha256": "0" * 64, "conf": {"robots": 1}, "seed": 1, "completion": 0.75, "time_limit_s": 1800.0,
             "camera": True, "camera_every": 4}
    assert keys == [hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:20]]
    lossy = jobs(Study(worlds=[w], robots=[1], seeds=[1], detection_drop=0.5), str(tmp_path))
    late = jobs(Study(worlds=[w], robots=[1], seeds=[1], camera_delay_steps=3), str(tmp_path))
    assert len({keys[0], lossy[0].key, late[0].key}) == 3
    assert lossy[0].detection_drop == 0.5 and late[0].camera_delay_steps == 3


def test_bad_values_are_refused(tmp_path, capsys):
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    assert run(ap.parse_args(["--detection-drop", "2", "--out", str(tmp_path / "s")])) == 2
    assert "--detection-drop must be in [0, 1]" in capsys.readouterr().err
    assert run(ap.parse_args(["--detection-delay", "-1", "--out", str(tmp_path / "s")])) == 2


def test_the_camera_follows_the_link_profile_at_its_fractional_frame_period():
    from batch_sim.mission import camera_link
    from hil_stub.robot.profiles import load_profile
    bt = load_profile("bluetooth")
    every, delay = camera_link(bt)
    # One frame per wire time of a frame beside the 20 Hz sensor packets (not rounded to whole steps) ...
    assert every == pytest.approx(10.0 * bt.stream_frame_seconds(20.0))
    assert 4 < every < 5
    # ... reaching the controller after its own wire time, the previous frame's tail in the radio's
    # buffer, one latency and one control step: 0.68 s over bluetooth; a bare wire has no buffer.
    assert delay == pytest.approx(every + 1 + 10 * (1024 / (8000 - 20 * 28) + 0.015))
    ideal_every, ideal_delay = camera_link(load_profile("ideal"))
    assert ideal_delay == pytest.approx(ideal_every + 1)
    # Paced below the radio (the agent host's automatic budget): slower frames, no buffer wait.
    p_every, p_delay = camera_link(bt, pace_bps=7600)
    assert p_every == pytest.approx(10 * 3203 / (7600 - 560)) and p_delay == pytest.approx(p_every + 1 + 0.15)
    assert camera_link(bt, pace_bps=11520) == (every, delay)     # a budget above the radio: unpaced
    with pytest.raises(ValueError, match="pace_bps"):
        camera_link(bt, pace_bps=100)
    spec = dict(world=load_world(THESIS), robots=2, seed=1, completion=1.0, time_limit_s=60.0, camera=True)
    r = run_mission(MissionSpec(**spec, camera_every=every, camera_delay_steps=delay))
    assert r.steps == 600
    assert all(abs(f - 600 / every) <= 1 for f in r.camera_frames), r.camera_frames   # 139, not 120
    assert run_mission(MissionSpec(**spec, camera_every=4)).camera_frames == [150, 150]
    with pytest.raises(ValueError, match="camera_every"):
        run_mission(MissionSpec(**spec, camera_every=0.5))
