"""Studies: over generated layouts and world files (recorded in the study folder), censored runs
counted in the statistics, resumed after an interruption without redoing finished runs, and the
same rows on a Dask cluster of worker processes as locally."""
import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from mas_components import require_module  # noqa: E402

require_module("agent_core")

from batch_sim.__main__ import add_arguments, run  # noqa: E402
from batch_sim.study import Study, prepare_worlds, run_study, summarise_rows  # noqa: E402
from hil_stub.world import reach  # noqa: E402
from hil_stub.world.loader import load_world  # noqa: E402

SMALL = os.path.join(os.path.dirname(__file__), "..", "..", "..", "tests", "e2e", "small_world.toml")


def _args(*argv):
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    return ap.parse_args(list(argv))


def _small_study(out, robots=(1,), seeds=(1, 2), limit=15.0):
    return Study(worlds=prepare_worlds([SMALL], [], str(out)), robots=list(robots), seeds=list(seeds),
                 completion=0.3, time_limit_s=limit, camera=False)


def _same(rows):
    """A run's outcome: not its wall time, nor the commit (HEAD can move between two studies)."""
    return [{k: v for k, v in r.items() if k not in ("wall_s", "commit")} for r in rows]


def test_layouts_and_world_files_in_one_study_are_recorded(tmp_path):
    out = tmp_path / "s"
    rc = run(_args("--layouts", "maze:2", "--layouts", "rooms:1", "--world", SMALL, "--robots", "1",
                   "--seeds", "1", "--time-limit", "3", "--no-camera", "--workers", "1", "--out", str(out)))
    assert rc == 0
    with open(out / "summary.json", encoding="utf-8") as f:
        summary = json.load(f)
    worlds = {w["name"]: w for w in summary["study"]["worlds"]}
    assert set(worlds) == {"small_world", "maze-1", "maze-2", "rooms-1"}
    assert worlds["maze-2"]["layout_class"] == "maze" and worlds["maze-2"]["layout_seed"] == 2
    for w in worlds.values():                  # the layout files themselves, loadable and reachable
        world = load_world(out / w["file"])
        assert reach.check(world).ok
    with open(out / "runs.csv", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["family"], r["world"]) for r in rows) == [
        ("maze", "maze-1"), ("maze", "maze-2"), ("rooms", "rooms-1"), ("small_world", "small_world")]
    assert {c["family"] for c in summary["configurations"]} == {"maze", "rooms", "small_world"}


def test_bad_layout_spec_is_refused(tmp_path, capsys):
    assert run(_args("--layouts", "hall:3", "--out", str(tmp_path / "s"))) == 2
    assert "unknown class 'hall'" in capsys.readouterr().err


def test_censored_runs_are_counted_not_dropped():
    study = Study(worlds=[], robots=[1], seeds=[1, 2, 3, 4], time_limit_s=400.0)
    rows = [{"family": "f", "robots": 1, "completed": c, "time_to_complete_s": t, "mission_time_s": m,
             "total_distance_cm": 100.0} for c, t, m in
            ((True, 100.0, 100.0), (True, 200.0, 200.0), (True, 300.0, 300.0), (False, None, 400.0))]
    (s,) = summarise_rows(study, rows)
    assert (s["runs"], s["completed"], s["censored"]) == (4, 3, 1)
    assert s["time"]["n"] == 3 and s["time"]["mean"] == pytest.approx(200.0)   # Table 3: completed only
    assert s["survival"]["rmst"] == pytest.approx(250.0)                        # every run
    assert s["survival"]["km_median"] == pytest.approx(200.0)


def test_interrupted_study_resumes_without_redoing_runs(tmp_path):
    out = tmp_path / "s"
    study = _small_study(out, seeds=(1, 2, 3, 4))
    seen = []

    def stop_after_two(done, total, row, resumed):
        seen.append(row["key"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, str(out), workers=1, progress=stop_after_two)
    kept = sorted(os.listdir(out / "runs"))
    assert len(kept) >= 2 and set(seen) <= {k[:-5] for k in kept}
    stamps = {k: os.stat(out / "runs" / k).st_mtime_ns for k in kept}
    calls = []
    rows = run_study(study, str(out), workers=1, progress=lambda d, t, row, r: calls.append((row, r)))
    resumed = calls[0][1]
    assert calls[0][0] is None and resumed >= 2
    assert len([c for c in calls if c[0] is not None]) == 4 - resumed     # only the missing runs ran
    assert {k: os.stat(out / "runs" / k).st_mtime_ns for k in kept} == stamps   # finished runs untouched
    fresh = run_study(_small_study(tmp_path / "f", seeds=(1, 2, 3, 4)), str(tmp_path / "f"), workers=1)
    assert _same(rows) == _same(fresh)


def test_killed_study_resumes(tmp_path):
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "batch_sim", "--world", SMALL, "--robots", "1", "--seeds", "6",
           "--completion", "0.3", "--time-limit", "30", "--no-camera", "--workers", "1", "--out", str(out)]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            runs = out / "runs"
            if runs.is_dir() and len([n for n in os.listdir(runs) if n.endswith(".json")]) >= 2:
                break
            assert p.poll() is None, "the study ended before it could be killed"
            time.sleep(0.05)
        os.killpg(p.pid, signal.SIGKILL)
    finally:
        p.wait(timeout=30)
    kept = sorted(n for n in os.listdir(out / "runs") if n.endswith(".json"))
    assert 2 <= len(kept) < 6
    before = {k: (out / "runs" / k).read_bytes() for k in kept}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} of 6 runs already done" in r.stdout
    assert r.stdout.count("] small_world robots 1 seed") == 6 - len(kept)
    assert {k: (out / "runs" / k).read_bytes() for k in kept} == before
    with open(out / "runs.csv", encoding="utf-8") as f:
        assert sorted(int(row["seed"]) for row in csv.DictReader(f)) == [1, 2, 3, 4, 5, 6]


def test_dask_cluster_of_worker_processes_gives_the_local_results(tmp_path):
    from distributed import LocalCluster
    local = run_study(_small_study(tmp_path / "l", robots=(1, 2)), str(tmp_path / "l"), workers=2)
    with LocalCluster(n_workers=3, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        dask = run_study(_small_study(tmp_path / "d", robots=(1, 2)), str(tmp_path / "d"),
                         scheduler=cluster.scheduler_address)
    assert len(local) == 4
    assert _same(dask) == _same(local)


def test_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    rc = run(_args("--world", SMALL, "--robots", "1", "--seeds", "1", "--scheduler", "tcp://127.0.0.1:9",
                   "--out", str(tmp_path / "s")))
    assert rc == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err


_FAULTS = r"""
import resource, sys
from batch_sim.mission import MissionSpec, run_mission
from batch_sim.study import Study, jobs, prepare_worlds, run_job
from hil_stub.world.loader import default_world
def faults(fn):
    r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    fn()
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0
spec = MissionSpec(world=default_world(), robots=1, seed=1, time_limit_s=20.0, camera=False)
run_mission(spec)
plain = faults(lambda: run_mission(spec))
study = Study(worlds=prepare_worlds([], [], sys.argv[1]), robots=[1], seeds=[1], time_limit_s=10.0, camera=False)
job = jobs(study, sys.argv[1])[0]
run_job(job)
print(plain, faults(lambda: run_job(job)))
"""


def test_runs_on_a_dask_worker_keep_their_arrays_on_the_heap(tmp_path):
    # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which turns off glibc's
    # dynamic mmap threshold: each map-sized array was mapped and faulted in again (2.5-3.5x
    # the CPU time per run). run_job puts the thresholds back.
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    r = subprocess.run([sys.executable, "-c", _FAULTS, str(tmp_path / "s")], env=env, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    plain, tuned = (int(v) for v in r.stdout.split())
    assert plain > 20000 and tuned < plain / 10, (plain, tuned)
