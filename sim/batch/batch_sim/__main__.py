"""`python -m batch_sim` (also `epuck-mas batch`): parametric studies in the batch simulator.

    python -m batch_sim --robots 1-5 --seeds 5 --out studies/agents
    python -m batch_sim --robots 3 --sweep planner.charge.q_max=0.01,0.1,0.5,1,5,10 --seeds 5
    python -m batch_sim --robots 1-4 --layouts maze:20,rooms:20 --world sim/hil_stub/worlds/thesis_arena.toml
    python -m batch_sim --robots 3 --layouts clutter:50 --scheduler tcp://10.0.0.5:8786 --out studies/clutter

A study folder keeps one file per finished run: the same command on the same --out resumes it.
"""
from __future__ import annotations

import argparse
import sys
import time


def _int_list(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-", 1)
            out += list(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    return out


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--world", action="append", default=[], metavar="FILE",
                    help="world file (repeatable; default: the thesis arena unless --layouts is given)")
    ap.add_argument("--layouts", action="append", default=[], metavar="CLASS:K",
                    help="K generated layouts of a class (open, clutter, rooms, corridors, maze), layout seeds "
                         "1..K; 'maze:20,rooms:5' or 'maze:3-7' (repeatable)")
    ap.add_argument("--robots", default="3", help="robot counts: '3', '1-5' or '2,4,6' (default 3)")
    ap.add_argument("--seeds", default="5", help="number of seeds (N -> 1..N) or a list '1,7,9' (default 5)")
    ap.add_argument("--sweep", action="append", default=[], metavar="PARAM=V1,V2,...",
                    help="controller parameter to sweep, e.g. planner.charge.q_max=0.1,0.5 (repeatable)")
    ap.add_argument("--controller", default=None, metavar="NAME[,NAME]",
                    help="named controller configuration(s): default, thesis, or 'thesis,default' to run both "
                         "side by side (a study dimension like --sweep; default: default)")
    ap.add_argument("--completion", type=float, default=0.75, help="explored fraction to complete (default 0.75)")
    ap.add_argument("--time-limit", type=float, default=1800.0,
                    help="mission seconds before a run gives up (it then counts as censored)")
    ap.add_argument("--no-camera", action="store_true", help="no camera frames (faster)")
    ap.add_argument("--camera-hz", type=float, default=2.5,
                    help="camera frames per mission second per robot, at most the 10 Hz control rate "
                         "(default 2.5, the Bluetooth link's rate; a full-stack run at x4 gets about 1.1)")
    ap.add_argument("--detection-drop", type=float, default=0.0, metavar="P",
                    help="share of camera frames whose detections are lost before the controller (0..1, default 0)")
    ap.add_argument("--detection-delay", type=float, default=0.0, metavar="S",
                    help="mission seconds from taking a frame to its detections reaching the controller "
                         "(rounded to control steps; default 0)")
    ap.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    ap.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                    help="run on this Dask distributed scheduler's workers instead of local processes")
    ap.add_argument("--out", default=None,
                    help="output folder (default studies/<date-time>); an existing study folder is resumed")


def _v(v) -> str:
    return v if isinstance(v, str) else f"{v:g}"


def _fmt(v) -> str:
    return "beyond the data" if v is None else f"{v:.1f}"


def run(a: argparse.Namespace) -> int:
    from .study import Study, prepare_worlds, run_study, summarise_rows
    try:
        robots = _int_list(a.robots)
        seeds = list(range(1, int(a.seeds) + 1)) if a.seeds.isdigit() else _int_list(a.seeds)
        sweep = {}
        for s in a.sweep:
            k, _, vals = s.partition("=")
            sweep[k.strip()] = [float(v) for v in vals.split(",") if v]
            if not sweep[k.strip()]:
                raise ValueError(f"--sweep {s}: no values")
        if a.controller is not None:
            import agent_core as ac
            names = [n.strip() for n in a.controller.split(",") if n.strip()]
            bad = [n for n in names if n not in ac.CONTROLLER_PRESETS]
            if not names or bad:
                raise ValueError(f"--controller {a.controller}: expected names from {', '.join(ac.CONTROLLER_PRESETS)}")
            sweep["controller"] = names
    except ValueError as e:
        print(f"batch_sim: {e}", file=sys.stderr)
        return 2
    if not 0 < a.camera_hz <= 10.0:
        print(f"batch_sim: --camera-hz must be in (0, 10], got {a.camera_hz:g}", file=sys.stderr)
        return 2
    if not robots or not seeds or any(n < 1 for n in robots):
        print("batch_sim: need at least one robot count >= 1 and one seed", file=sys.stderr)
        return 2
    if not 0 <= a.detection_drop <= 1 or not 0 <= a.detection_delay <= 60:
        print("batch_sim: --detection-drop must be in [0, 1] and --detection-delay in [0, 60] s", file=sys.stderr)
        return 2
    if a.workers is not None and a.workers < 1:
        print("batch_sim: --workers must be >= 1", file=sys.stderr)
        return 2
    if not a.time_limit > 0 or not 0 < a.completion <= 1:
        print("batch_sim: --time-limit must be > 0 and --completion in (0, 1]", file=sys.stderr)
        return 2
    out = a.out or f"studies/{time.strftime('%Y%m%d-%H%M%S')}"
    try:
        worlds = prepare_worlds(a.world, a.layouts, out)
    except ValueError as e:          # WorldError and bad --layouts specs are ValueErrors
        print(f"batch_sim: {e}", file=sys.stderr)
        return 2
    study = Study(worlds=worlds, robots=robots, seeds=seeds, sweep=sweep, completion=a.completion,
                  time_limit_s=a.time_limit, camera=not a.no_camera,
                  camera_every=max(1, round(10.0 / a.camera_hz)), camera_delay_steps=round(a.detection_delay * 10.0),
                  detection_drop=a.detection_drop)
    t0 = time.monotonic()

    def progress(done, total, row, resumed):
        if row is None:
            print(f"resuming {out}: {resumed} of {total} runs already done", flush=True)
            return
        wall = time.monotonic() - t0
        new = done - resumed
        rate = new / wall * 60 if wall > 0 else 0.0
        eta = (total - done) / (new / wall) if new and wall > 0 else 0.0
        ttc = row["time_to_complete_s"]
        print(f"[{done}/{total}] {row['world']} robots {row['robots']} seed {row['seed']}"
              + "".join(f" {k}={_v(row[k])}" for k in sweep)
              + (f": complete in {ttc:.1f} s" if ttc else
                 f": stopped at the limit ({row['explored_fraction'] * 100:.1f} % explored)")
              + f"  ({rate:.1f} runs/min, {eta / 60:.1f} min left)", flush=True)

    where = f"the Dask scheduler {a.scheduler}" if a.scheduler else "local worker processes"
    print(f"{len(worlds)} world(s) x {len(robots)} robot count(s) x {len(seeds)} seed(s)"
          + (f" x {len(sweep)} swept parameter(s)" if sweep else "") + f" on {where}", flush=True)
    try:
        rows = run_study(study, out, workers=a.workers, progress=progress, scheduler=a.scheduler)
    except (KeyError, ValueError) as e:
        print(f"batch_sim: {e}", file=sys.stderr)
        return 2
    except ImportError as e:          # a Dask worker without this repository's packages or bindings
        print(f"batch_sim: a worker cannot import {e.name or e}: start the workers after "
              f"`source scripts/env.sh` on a machine set up with scripts/setup", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished runs are kept in {out}/runs; the same command resumes", file=sys.stderr)
        return 130
    print(f"\n{len(rows)} runs, {time.monotonic() - t0:.0f} s wall; results in {out}")
    print("time to complete: Kaplan-Meier median and restricted mean over every run (runs stopped at the "
          "limit are censored); Table 3 mean and sd over the completed runs only")
    for s in summarise_rows(study, rows):
        t, v = s["time"], s["survival"]
        lo, hi = v["km_median_ci95"]
        label = f"{s['family']} robots {s['robots']}" + "".join(f" {k}={_v(s[k])}" for k in sweep)
        median = (f"median {v['km_median']:.1f} s (95 % CI {_fmt(lo)} to {_fmt(hi)})" if v["km_median"] is not None
                  else f"median not reached by the {v['limit']:g} s limit")
        table3 = (f"n {t['n']}, mean {t['mean']:.1f}, sd {t['sd']:.1f}, min {t['min']:.1f}, max {t['max']:.1f}"
                  if t["n"] else "none")
        print(f"  {label}: {s['completed']}/{s['runs']} complete ({v['completion_rate'] * 100:.0f} %); {median}; "
              f"restricted mean {v['rmst']:.1f} +/- {v['rmst_ci95']:.1f} s; completed runs: {table3}; "
              f"censored {s['censored']}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="batch_sim", description=__doc__.split("\n")[0])
    add_arguments(ap)
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
