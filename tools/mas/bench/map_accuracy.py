"""Map accuracy benchmark (prints figures; not a test): how much of each mission's map is wrong
against the world's geometry (batch_sim.map_accuracy), per layout class, with the thesis's object
fill (Appendix B) on and off, and what the fill does to the time to complete.

    python tools/mas/bench/map_accuracy.py [--classes thesis,open,clutter,rooms,corridors,maze]
        [--robots 3] [--layouts 5] [--workers 2] [--scheduler HOST:PORT] [--margin 3]

Layout k of a class runs with seed 1 (the exploration benchmark's choice); the thesis arena with
seeds 1..K. Default controller, 75 % completion, limit 3 T* (T* = 649/N s), no camera. Per run:
the share of the explored cells that are floor marked occupied (farther than --margin cm from
every wall, box, cylinder and the arena edge), and free cells inside an obstacle. The runs go
to a local Dask cluster of --workers processes, or to the Dask scheduler at --scheduler (its
workers need this repository's Python packages and the agent_core bindings: source
scripts/env.sh before `dask worker`), like `epuck-mas batch`.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

CLASSES = ("thesis", "open", "clutter", "rooms", "corridors", "maze")
T1 = 649.0


def _one(job):
    from batch_sim import map_accuracy
    from batch_sim.mission import MissionSpec, run_mission
    from hil_stub.world import layouts
    from hil_stub.world.loader import default_world_path, load_world
    from state_server import config as server_config
    cls, k, n, fill, margin = job
    world = load_world(str(default_world_path())) if cls == "thesis" else layouts.generate(cls, k).world
    cfg = server_config.Config()
    cfg.fill.enabled = fill
    seed = k if cls == "thesis" else 1
    r = run_mission(MissionSpec(world=world, robots=n, seed=seed, time_limit_s=round(3 * T1 / n, 1), camera=False,
                                server_cfg=cfg, keep_map=True))
    acc = map_accuracy.score(r.final_p, world, cfg.arena.cell_cm, cfg.coverage.free_below,
                             cfg.coverage.occupied_above, margin)
    return {"cls": cls, "k": k, "n": n, "fill": fill, "completed": r.completed,
            "t": r.time_to_complete_s if r.completed else r.mission_time_s, **acc.as_dict()}


def _spread(jobs: list, workers: int, scheduler: str | None):
    """Each job's row as it finishes, from the Dask scheduler at `scheduler` or a local cluster
    of `workers` processes (ValueError when the scheduler cannot be reached)."""
    import dask
    from distributed import Client, LocalCluster, as_completed
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise ValueError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    else:
        # The workers' sampling profiler costs about a third of this Python-heavy loop (sim/batch/README.md).
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1, dashboard_address=None)
        client = Client(cluster)
    try:
        for f in as_completed([client.submit(_one, j, pure=False) for j in jobs]):
            yield f.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--classes", default=",".join(CLASSES))
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--layouts", type=int, default=5, help="layouts per class (thesis arena: seeds)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local Dask worker processes")
    ap.add_argument("--scheduler", metavar="HOST:PORT", help="run on this Dask scheduler instead")
    ap.add_argument("--margin", type=float, default=3.0, help="cm from an obstacle a hit may land")
    a = ap.parse_args(argv)
    classes = [c for c in a.classes.split(",") if c]
    bad = [c for c in classes if c not in CLASSES]
    if bad or not classes or not 1 <= a.robots <= 6 or a.layouts < 1 or a.workers < 1 or a.margin < 0:
        ap.error(f"--classes from {', '.join(CLASSES)}; --robots 1..6, --layouts >= 1, --workers >= 1, --margin >= 0")
    jobs = [(c, k, a.robots, fill, a.margin) for c in classes for k in range(1, a.layouts + 1) for fill in (True, False)]
    t0, rows = time.monotonic(), []
    try:
        for i, r in enumerate(_spread(jobs, a.workers, a.scheduler), 1):
            rows.append(r)
            if i % 10 == 0 or i == len(jobs):
                print(f"  {i}/{len(jobs)} runs, {(time.monotonic() - t0) / 60:.1f} wall min", flush=True)
    except ValueError as e:
        print(f"map_accuracy: {e}", file=sys.stderr)
        return 2
    print(f"\nMap accuracy: default controller, N = {a.robots}, {a.layouts} layouts per class (thesis arena: seeds), "
          f"75 %, limit 3 T*, no camera; floor marked occupied = farther than {a.margin:g} cm from every obstacle. "
          "Medians over the runs; time: mean min(T, 3 T*).\n")
    print("| class | fill | complete | mean time s | occupied, % of explored | floor marked occupied, % of explored | "
          "free cells inside obstacles |")
    print("|---|---|---|---|---|---|---|")
    for c in classes:
        for fill in (True, False):
            rs = [r for r in rows if r["cls"] == c and r["fill"] == fill]
            occ = np.median([r["occupied"] / r["explored"] * 100 for r in rs])
            fo = np.median([r["false_occupied_share"] * 100 for r in rs])
            print(f"| {c} | {'on' if fill else 'off'} | {sum(r['completed'] for r in rs)}/{len(rs)} | "
                  f"{np.mean([r['t'] for r in rs]):.0f} | {occ:.1f} | {fo:.1f} | {np.median([r['false_free'] for r in rs]):.0f} |")
    print(f"\nwall time {(time.monotonic() - t0) / 60:.1f} min")
    return 0


if __name__ == "__main__":
    sys.exit(main())
