"""Study throughput (a benchmark, not a test): runs per wall minute of one batch study, run with
local worker processes and on a local Dask cluster of worker processes, and whether the two give
the same rows.

    python tools/mas/bench/throughput.py [--runs 8] [--robots 3] [--workers 2] [--time-limit 1800]
        [--no-camera] [--rounds 2] [--layouts CLASS:K] [--profile] [--out runs/throughput]
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time

from batch_sim.study import Study, prepare_worlds, run_study


def study_in(out: str, a) -> Study:
    worlds = prepare_worlds([], [a.layouts] if a.layouts else [], out)
    return Study(worlds=worlds, robots=[a.robots], seeds=list(range(1, max(1, a.runs // len(worlds)) + 1)),
                 completion=a.completion, time_limit_s=a.time_limit, camera=not a.no_camera)


def timed(out: str, a, **where) -> tuple[list[dict], float]:
    shutil.rmtree(out, ignore_errors=True)        # a fresh folder: no resumed runs
    study = study_in(out, a)
    t0 = time.monotonic()
    rows = run_study(study, out, **where)
    return rows, time.monotonic() - t0


def _plain(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=8, help="runs per way (seeds 1..runs)")
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local processes and Dask workers")
    ap.add_argument("--completion", type=float, default=0.75)
    ap.add_argument("--time-limit", type=float, default=1800.0, help="mission s per run")
    ap.add_argument("--no-camera", action="store_true")
    ap.add_argument("--rounds", type=int, default=2, help="local / Dask rounds, alternated")
    ap.add_argument("--layouts", help="CLASS:K generated layouts instead of the thesis arena")
    ap.add_argument("--profile", action="store_true", help="leave the Dask workers' sampling profiler on")
    ap.add_argument("--out", default="runs/throughput")
    a = ap.parse_args()
    import dask
    from distributed import LocalCluster

    figures = []
    t0 = time.monotonic()
    # The workers' sampling profiler costs about a third of this Python-heavy loop (sim/batch/README.md).
    with dask.config.set({"distributed.worker.profile.enabled": a.profile}), LocalCluster(n_workers=a.workers, processes=True, threads_per_worker=1, dashboard_address=None) as c:
        print(f"Dask cluster of {a.workers} worker processes up in {time.monotonic() - t0:.1f} s (not counted)")
        # Alternate the two ways, so that a change in the machine's load hits both alike.
        for k in range(a.rounds):
            local, wall = timed(os.path.join(a.out, "local"), a, workers=a.workers)
            figures.append((f"round {k + 1}: local, {a.workers} worker processes", len(local), wall))
            print(f"round {k + 1}: local {len(local)} runs in {wall:.1f} s", flush=True)
            dask, wall = timed(os.path.join(a.out, "dask"), a, scheduler=c.scheduler_address)
            figures.append((f"round {k + 1}: local Dask cluster, {a.workers} workers", len(dask), wall))
            print(f"round {k + 1}: Dask {len(dask)} runs in {wall:.1f} s", flush=True)
            if _plain(local) != _plain(dask):
                print("the rows differ between local and Dask")
                return 1

    mission = sum(r["time_to_complete_s"] or r["mission_time_s"] for r in local)
    print(f"\n{a.robots} robots, {'layouts ' + a.layouts if a.layouts else 'thesis arena'}, "
          f"{a.completion:.0%} completion, limit {a.time_limit:g} s, cameras {'off' if a.no_camera else 'on'}, "
          f"{os.cpu_count()} cores")
    print(f"{'where':42} {'runs':>5} {'wall s':>8} {'runs/min':>9} {'mission s per wall s':>21}")
    for name, n, w in figures:
        print(f"{name:42} {n:5d} {w:8.1f} {n / w * 60:9.2f} {mission / w:21.1f}")
    print("same rows locally and on Dask: yes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
