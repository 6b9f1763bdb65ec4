"""`python -m batch_sim` (also `epuck-mas batch`): parametric studies in the batch simulator.

    python -m batch_sim --robots 1-5 --seeds 5 --out studies/agents
    python -m batch_sim --robots 3 --sweep planner.charge.q_max=0.01,0.1,0.5,1,5,10 --seeds 5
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
    ap.add_argument("--world", help="world file (default: the thesis arena)")
    ap.add_argument("--robots", default="3", help="robot counts: '3', '1-5' or '2,4,6' (default 3)")
    ap.add_argument("--seeds", default="5", help="number of seeds (N -> 1..N) or a list '1,7,9' (default 5)")
    ap.add_argument("--sweep", action="append", default=[], metavar="PARAM=V1,V2,...",
                    help="controller parameter to sweep, e.g. planner.charge.q_max=0.1,0.5 (repeatable)")
    ap.add_argument("--completion", type=float, default=0.75, help="explored fraction to complete (default 0.75)")
    ap.add_argument("--time-limit", type=float, default=1800.0, help="mission seconds before a run gives up")
    ap.add_argument("--no-camera", action="store_true", help="no camera frames (faster)")
    ap.add_argument("--camera-hz", type=float, default=2.5,
                    help="camera frames per mission second per robot, at most the 10 Hz control rate "
                         "(default 2.5, the Bluetooth link's rate; a full-stack run at x4 gets about 1.1)")
    ap.add_argument("--workers", type=int, help="parallel worker processes (default: cores)")
    ap.add_argument("--out", default=None, help="output folder (default studies/<date-time>)")


def run(a: argparse.Namespace) -> int:
    from .study import Study, run_study
    try:
        robots = _int_list(a.robots)
        seeds = list(range(1, int(a.seeds) + 1)) if a.seeds.isdigit() else _int_list(a.seeds)
        sweep = {}
        for s in a.sweep:
            k, _, vals = s.partition("=")
            sweep[k.strip()] = [float(v) for v in vals.split(",") if v]
            if not sweep[k.strip()]:
                raise ValueError(f"--sweep {s}: no values")
    except ValueError as e:
        print(f"batch_sim: {e}", file=sys.stderr)
        return 2
    if not 0 < a.camera_hz <= 10.0:
        print(f"batch_sim: --camera-hz must be in (0, 10], got {a.camera_hz:g}", file=sys.stderr)
        return 2
    if not robots or not seeds or any(n < 1 for n in robots):
        print("batch_sim: need at least one robot count >= 1 and one seed", file=sys.stderr)
        return 2
    out = a.out or f"studies/{time.strftime('%Y%m%d-%H%M%S')}"
    study = Study(world_file=a.world, robots=robots, seeds=seeds, sweep=sweep, completion=a.completion,
                  time_limit_s=a.time_limit, camera=not a.no_camera,
                  camera_every=max(1, round(10.0 / a.camera_hz)))
    t0 = time.monotonic()

    def progress(done, total, row):
        ttc = row["time_to_complete_s"]
        print(f"[{done}/{total}] robots {row['robots']} seed {row['seed']}"
              + "".join(f" {k}={row[k]:g}" for k in sweep)
              + (f": complete in {ttc:.1f} s" if ttc else f": not complete ({row['explored_fraction'] * 100:.1f} %)")
              + f"  (wall {time.monotonic() - t0:.0f} s)", flush=True)

    try:
        rows = run_study(study, out, workers=a.workers, progress=progress)
    except (KeyError, ValueError) as e:
        print(f"batch_sim: {e}", file=sys.stderr)
        return 2
    from .study import summarise_rows
    print(f"\n{len(rows)} runs in {time.monotonic() - t0:.0f} s wall; results in {out}")
    for s in summarise_rows(study, rows):
        t = s["time"]
        label = f"robots {s['robots']}" + "".join(f" {k}={s[k]:g}" for k in sweep)
        print(f"  {label}: {s['completed']}/{s['runs']} complete; time mean {t['mean']:.1f} s, sd {t['sd']:.1f}, "
              f"min {t['min']:.1f}, max {t['max']:.1f}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="batch_sim", description=__doc__.split("\n")[0])
    add_arguments(ap)
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
