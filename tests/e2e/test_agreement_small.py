"""A small run of the agreement benchmark (tools/mas/bench/agreement.py): the same seeds through
the full stack and the batch simulator, cameras on, over the bluetooth link that the batch models.
Two seeds cannot give a statistic; what this test holds is that both ways complete on every
seed, that the batch starts its robots as the full stack's did and paces its camera as the agent
hosts paced theirs, and that their mean times to
complete lie within 25 % of each other (the benchmark's 10 seeds are for the statistic, see
README)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from e2e_helpers import REPO, mission_wall_budget

# Its subprocess may take 3 mission budgets (two full-stack missions and the batch): so may the test.
pytestmark = [pytest.mark.slow, pytest.mark.timeout(3 * mission_wall_budget() + 60)]


def test_full_stack_and_batch_complete_and_roughly_agree(tmp_path, mas_env):
    out = tmp_path / "agreement"
    proc = subprocess.run([sys.executable, os.path.join(REPO, "tools", "mas", "bench", "agreement.py"),
                           "--robots", "3", "--seeds", "1-2", "--completion", "0.6", "--time-limit", "900",
                           "--out", str(out)], cwd=REPO, env=mas_env, capture_output=True, text=True,
                          timeout=3 * mission_wall_budget())
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    rows = json.loads((out / "agreement.json").read_text())
    assert len(rows) == 4 and all(r["rc"] == 0 for r in rows), rows
    # The batch robots start when the same seed's full-stack robots first moved (the agent hosts
    # come up one after another), read from the run's telemetry with its stops and link errors.
    for full, bat in zip(rows[0::2], rows[1::2]):
        assert full["way"] == "full" and bat["way"] == "batch" and full["seed"] == bat["seed"]
        assert len(full["first_move_s"]) == 3 and bat["start_s"] == full["first_move_s"], (full, bat)
        assert full["pose_stale_stop_s"] >= 0 and full["link_down_stop_s"] >= 0, full
        # Its camera comes as over the stream pace the same seed's agent hosts chose behind the
        # bluetooth radio (logged by each; below the radio's 8000 B/s).
        assert full["stream_pace_bps"] is not None and 5000 < full["stream_pace_bps"] < 8000, full
        assert bat["pace_bps"] == full["stream_pace_bps"], (full, bat)
    mean = {w: sum(r["time_to_complete_s"] for r in rows if r["way"] == w) / 2 for w in ("full", "batch")}
    assert abs(mean["batch"] - mean["full"]) < 0.25 * mean["full"], mean
    assert (out / "agreement.png").stat().st_size > 10_000
    assert "permutation p" in proc.stdout
