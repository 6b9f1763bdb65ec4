"""The batch command line: the camera rate is chosen in Hz, checked, and recorded in the study."""
import argparse
import json
import os

import pytest

from mas_components import require_module  # noqa: E402

require_module("agent_core")

from batch_sim.__main__ import add_arguments, run  # noqa: E402

SMALL = os.path.join(os.path.dirname(__file__), "..", "..", "..", "tests", "e2e", "small_world.toml")


def _args(*argv):
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    return ap.parse_args(list(argv))


@pytest.mark.parametrize("hz", ["0", "-1", "11"])
def test_camera_rate_outside_the_control_rate_is_refused(hz, tmp_path, capsys):
    assert run(_args("--camera-hz", hz, "--out", str(tmp_path))) == 2
    assert "--camera-hz must be in (0, 10]" in capsys.readouterr().err


def test_camera_rate_becomes_steps_per_frame_in_the_study(tmp_path):
    out = tmp_path / "study"
    rc = run(_args("--world", SMALL, "--robots", "1", "--seeds", "1", "--completion", "0.2",
                   "--time-limit", "20", "--camera-hz", "5", "--workers", "1", "--out", str(out)))
    assert rc == 0
    with open(out / "summary.json", encoding="utf-8") as f:
        study = json.load(f)["study"]
    assert study["camera_every"] == 2 and study["camera"] is True
