"""Figures of the whole system (a benchmark, not a test): wall time of the default mission, and
time to complete 75 % coverage (mission seconds) for 1 to 5 robots on the thesis arena, one
full-stack run each, plotted as the first scaling curve (thesis Fig. 32).

    python tools/mas/bench/scaling.py [--robots 1-5] [--time-scale 10] [--out runs/scaling]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", default="1-5")
    ap.add_argument("--time-scale", type=float, default=4.0)
    ap.add_argument("--time-limit", type=float, default=1800.0)
    ap.add_argument("--out", default="runs/scaling")
    a = ap.parse_args()
    lo, _, hi = a.robots.partition("-")
    counts = list(range(int(lo), int(hi or lo) + 1))
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for n in counts:
        run_dir = os.path.join(a.out, f"robots{n}")
        t0 = time.monotonic()
        rc = subprocess.call([sys.executable, "-m", "mas_cli", "sim", "--robots", str(n), "--time-scale",
                              str(a.time_scale), "--time-limit", str(a.time_limit), "--run-dir", run_dir, "--quiet"])
        wall = time.monotonic() - t0
        metrics = {}
        mp = os.path.join(run_dir, "metrics.json")
        if os.path.exists(mp):
            with open(mp, encoding="utf-8") as f:
                metrics = json.load(f)
        lag = None
        sp = os.path.join(run_dir, "summary.json")
        if os.path.exists(sp):
            with open(sp, encoding="utf-8") as f:
                lag = json.load(f).get("world_max_lag_s")
        rows.append({"robots": n, "rc": rc, "wall_s": round(wall, 1), "world_max_lag_s": lag,
                     "time_to_complete_s": metrics.get("time_to_complete_s"),
                     "total_distance_cm": metrics.get("total", {}).get("distance_cm")})
        print(f"robots {n}: wall {wall:.1f} s, time to complete {rows[-1]['time_to_complete_s']} s (mission)", flush=True)
    with open(os.path.join(a.out, "scaling.json"), "w", encoding="utf-8") as f:
        json.dump(rows, f, indent=2)
    done = [r for r in rows if r["time_to_complete_s"]]
    if done:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot([r["robots"] for r in done], [r["time_to_complete_s"] for r in done], "o-")
        ax.set_xlabel("number of agents")
        ax.set_ylabel("time to complete 75 % (mission s)")
        ax.set_title("full stack, thesis arena, one run each")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "time_vs_agents.png"), dpi=110)
    print("\nrobots  wall_s  time_to_complete_s  world_max_lag_s")
    for r in rows:
        ttc = f"{r['time_to_complete_s']:.1f}" if r["time_to_complete_s"] else "-"
        print(f"{r['robots']:6d}  {r['wall_s']:6.1f}  {ttc:>18}  {r['world_max_lag_s']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
