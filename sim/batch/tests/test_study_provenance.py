"""A study folder says how it was made: the commit (or "unknown" outside git), the command, the
configuration and the seeds, in study.json, in every run's file and row, and in summary.json."""
import csv
import json
import os
import re
import shutil
import subprocess
import sys

from mas_components import require_module  # noqa: E402

require_module("agent_core")

from batch_sim.study import Study, commit_id, prepare_worlds, run_study  # noqa: E402

SMALL = os.path.join(os.path.dirname(__file__), "..", "..", "..", "tests", "e2e", "small_world.toml")
COMMIT = re.compile(r"[0-9a-f]{40}(\+dirty)?")


def test_study_records_commit_command_configuration_and_seeds(tmp_path):
    out = str(tmp_path / "s")
    study = Study(worlds=prepare_worlds([SMALL], [], out), robots=[1], seeds=[3, 7], sweep={"controller": ["thesis"]},
                  completion=0.3, time_limit_s=3.0, camera=False)
    rows = run_study(study, out, workers=1)
    with open(os.path.join(out, "study.json"), encoding="utf-8") as f:
        meta = json.load(f)
    assert meta["seeds"] == [3, 7] and meta["robots"] == [1] and meta["sweep"] == {"controller": ["thesis"]}
    assert (meta["completion"], meta["time_limit_s"], meta["camera"]) == (0.3, 3.0, False)
    prov = meta["provenance"]
    assert COMMIT.fullmatch(prov["commit"]), prov
    assert prov["command"] and prov["python"] and prov["started_utc"].endswith("Z")
    (ctrl,) = prov["controllers"]              # the thesis preset, every parameter resolved
    assert ctrl["configuration"] == {"controller": "thesis"}
    assert ctrl["controller"]["stuck"]["enabled"] is False and ctrl["controller"]["planner"]["agent_charge"] == 100.0
    assert "min_width_px" in ctrl["detector"]
    with open(os.path.join(out, "runs.csv"), encoding="utf-8") as f:
        csv_rows = list(csv.DictReader(f))
    assert sorted(int(r["seed"]) for r in csv_rows) == [3, 7]
    assert {r["commit"] for r in csv_rows} == {prov["commit"]} and {r["controller"] for r in csv_rows} == {"thesis"}
    for r in rows:
        with open(os.path.join(out, "runs", f"{r['key']}.json"), encoding="utf-8") as f:
            assert json.load(f)["commit"] == prov["commit"]
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as f:
        summary = json.load(f)
    assert summary["commit"] == prov["commit"] and summary["run_commits"] == [prov["commit"]]


def test_commit_is_unknown_outside_git(tmp_path):
    import batch_sim
    pkg = tmp_path / "batch_sim"
    shutil.copytree(os.path.dirname(batch_sim.__file__), pkg, ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "GIT_CEILING_DIRECTORIES": str(tmp_path.parent)}
    r = subprocess.run([sys.executable, "-c", "import batch_sim.study as s; print(s.__file__); print(s.commit_id())"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    where, commit = r.stdout.split()
    assert where.startswith(str(tmp_path)) and commit == "unknown", r.stdout + r.stderr
    assert COMMIT.fullmatch(commit_id())          # and in this repository, its HEAD
