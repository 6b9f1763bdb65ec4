"""Screening of controller variants in the batch simulator: completion within 3 T* and
efficiency T*/T (T* = 649/N s, the ideal sweep of the thesis arena by N robots with the 13 cm
footprint at the base speed), per layout class and robot count. The figures in
control/README.md ("Choice by measurement") come from:

    python host/agent_host/bench/controller_screen.py --classes corridors,maze --robots 1,3 --runs 3

Layout k of a class runs with seed k; "thesis" as a class is the thesis arena (seeds 1..runs).

`--paired BASE OTHER...` (each STUDY_DIR:PARAM=VALUE, a batch study and one of its swept
values) pairs runs by seed: mean and sd of time to complete and distance, and per OTHER the mean
paired difference to BASE with a paired permutation test (scipy). `--chaos A B SEL...` compares
two studies seed by seed (B: the same mission with a tiny change, e.g. start poses moved 1 mm):
per selection the mean absolute difference of time to complete and distance, and the first
mission second at which the explored-cells curves differ by more than 1 % of the cells.

With more than one of --variants, each is also paired run by run with the first: the mean paired
difference of T*/T, the runs faster and slower, and a Wilcoxon signed-rank p (scipy).

`--summarise DIR...` instead reads the runs.csv of batch studies run with
`--controller thesis,default` (one study per robot count, time limit 3 T*) and prints, per
family and N, completion within 3 T* and the median T*/T of each controller side by side.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from multiprocessing import Pool

VARIANTS = {
    "thesis": {"controller": "thesis"},
    "default": {"controller": "default"},
    "random_walk": {"controller": "default", "escape.kind": "random_walk"},
    "no_gating": {"controller": "default", "planner.charge.visit_gating": False},
    "geodesic": {"controller": "default", "planner.geodesic.enabled": True},
    "geodesic_split": {"controller": "default", "planner.geodesic.enabled": True, "planner.geodesic.peer_share": 0.3},
    # Proportional heading control that slows down when off heading (turns on the spot when the
    # error exceeds 90 degrees) instead of the 200/150 bang-bang loop of about 18 cm radius.
    "proportional": {"controller": "default", "heading.mode": "proportional", "heading.slow_when_off": True},
    "proportional_geodesic": {"controller": "default", "heading.mode": "proportional",
                              "heading.slow_when_off": True, "planner.geodesic.enabled": True},
    # Tighter bang-bang turns: inner wheel 100 (about 8 cm radius), or on the spot above 90 degrees.
    "turn_inner_100": {"controller": "default", "heading.turn_inner": 100},
    "spin_90": {"controller": "default", "heading.spin_above": 1.5707963},
    # A more local pull (1/r^3; peers too), and the geodesic term with scraps ignored
    # (min_fill) and with a more global pull (1/d).
    "k3": {"controller": "default", "planner.distance_exponent": 3.0},
    "geodesic_fill": {"controller": "default", "planner.geodesic.enabled": True, "planner.geodesic.min_fill": 0.3},
    "geodesic_k1": {"controller": "default", "planner.geodesic.enabled": True, "planner.distance_exponent": 1.0},
    "geodesic_k1_fill": {"controller": "default", "planner.geodesic.enabled": True, "planner.distance_exponent": 1.0,
                         "planner.geodesic.min_fill": 0.3},
}
# Settings whose values name a member of an agent_core enum.
_ENUMS = {"escape.kind": "EscapeKind", "heading.mode": "HeadingMode"}


def _one(job):
    import agent_core as ac
    from batch_sim.mission import MissionSpec, run_mission
    from hil_stub.world import layouts
    from hil_stub.world.loader import default_world_path, load_world
    cls, k, n, var = job
    world = load_world(str(default_world_path())) if cls == "thesis" else layouts.generate(cls, k).world
    ctrl = dict(VARIANTS[var])
    for key, enum in _ENUMS.items():
        if key in ctrl:
            ctrl[key] = getattr(getattr(ac, enum), ctrl[key])
    tstar = 649.0 / n
    t0 = time.monotonic()
    r = run_mission(MissionSpec(world=world, robots=n, seed=k, time_limit_s=3 * tstar, camera=False, controller=ctrl))
    return {"cls": cls, "k": k, "n": n, "var": var, "completed": r.completed, "t": r.time_to_complete_s,
            "explored": r.explored_fraction, "escapes": r.total_escapes,
            "eff": tstar / r.time_to_complete_s if r.completed else 0.0, "wall_s": time.monotonic() - t0}


def summarise(dirs: list[str]) -> int:
    import csv
    import os
    groups: dict = {}
    for d in dirs:
        path = os.path.join(d, "runs.csv")
        if not os.path.isfile(path):
            print(f"controller_screen: {path}: no such file", file=sys.stderr)
            return 2
        with open(path, newline="", encoding="utf-8") as f:
            for r in csv.DictReader(f):
                groups.setdefault((r["family"], int(r["robots"]), r.get("controller") or "default"), []).append(r)
    ctrls = sorted({k[2] for k in groups}, key=lambda c: (c != "thesis", c))
    print("| family | N | " + " | ".join(f"{c}: complete within 3 T*, median T*/T" for c in ctrls) + " | default: escapes per run |")
    print("|---|---|" + "---|" * (len(ctrls) + 1))
    for fam, n in sorted({(k[0], k[1]) for k in groups}):
        tstar, cells = 649.0 / n, []
        for c in ctrls:
            rs = groups.get((fam, n, c), [])
            ok = [r["completed"] == "True" and float(r["time_to_complete_s"]) <= 3 * tstar + 1e-6 for r in rs]
            eff = [tstar / float(r["time_to_complete_s"]) if o else 0.0 for r, o in zip(rs, ok)]
            cells.append(f"{sum(ok)}/{len(rs)}, {statistics.median(eff):.2f}" if rs else "-")
        esc = groups.get((fam, n, "default"), [])
        cells.append(f"{statistics.mean(float(r.get('escapes') or 0) for r in esc):.1f}" if esc else "-")
        print(f"| {fam} | {n} | " + " | ".join(cells) + " |")
    return 0


def _study_runs(sel: str) -> dict:
    """STUDY_DIR:PARAM=VALUE -> {seed: run record} of the study's runs with that value."""
    import glob
    import os
    d, _, cond = sel.rpartition(":")
    key, _, value = cond.partition("=")
    if not d or not key:
        raise ValueError(f"{sel}: expected STUDY_DIR:PARAM=VALUE")
    out = {}
    for f in glob.glob(os.path.join(d, "runs", "*.json")):
        with open(f, encoding="utf-8") as fh:
            r = json.load(fh)
        if key not in r:
            raise ValueError(f"{sel}: the runs of {d} have no '{key}'")
        if float(r[key]) == float(value):
            out[int(r["seed"])] = r
    if not out:
        raise ValueError(f"{sel}: no runs")
    return out


def _time(r) -> float:
    return float(r["time_to_complete_s"]) if r["completed"] else float("nan")


def paired(base: str, others: list[str]) -> int:
    import numpy as np
    from scipy import stats

    def p_paired(d):
        d = d[np.isfinite(d)]
        return stats.permutation_test((d,), np.mean, permutation_type="samples", n_resamples=20000,
                                      random_state=1).pvalue

    b = _study_runs(base)
    t = np.array([_time(r) for r in b.values()])
    dist = np.array([r["total_distance_cm"] for r in b.values()])
    print(f"{base}: {len(b)} runs, {sum(r['completed'] for r in b.values())} complete; time {np.nanmean(t):.1f} "
          f"sd {np.nanstd(t, ddof=1):.1f} s; distance {dist.mean():.0f} sd {dist.std(ddof=1):.0f} cm")
    for o in others:
        r = _study_runs(o)
        seeds = sorted(set(b) & set(r))
        ot = np.array([_time(r[k]) for k in seeds])
        od = np.array([r[k]["total_distance_cm"] for k in seeds])
        dt = ot - np.array([_time(b[k]) for k in seeds])
        dd = od - np.array([b[k]["total_distance_cm"] for k in seeds])
        print(f"{o}: {len(seeds)} paired runs; time {np.nanmean(ot):.1f} sd {np.nanstd(ot, ddof=1):.1f} s; distance "
              f"{od.mean():.0f} sd {od.std(ddof=1):.0f} cm; paired difference time {np.nanmean(dt):+.1f} s "
              f"(p = {p_paired(dt):.2f}, faster in {int((dt < 0).sum())}), distance {dd.mean():+.0f} cm "
              f"(p = {p_paired(dd):.2f})")
    return 0


def chaos(a: str, b: str, selections: list[str], cells: int = 28800) -> int:
    import numpy as np
    for sel in selections:
        u, p = _study_runs(f"{a}:{sel}"), _study_runs(f"{b}:{sel}")
        seeds = sorted(set(u) & set(p))
        dt = np.array([abs(_time(u[k]) - _time(p[k])) for k in seeds])
        dd = np.array([abs(u[k]["total_distance_cm"] - p[k]["total_distance_cm"]) for k in seeds])
        first = []
        for k in seeds:
            cu, cp = np.array(u[k]["explored_curve"]), np.array(p[k]["explored_curve"])
            n = min(len(cu), len(cp))
            off = np.abs(cu[:n, 1] - cp[:n, 1]) * cells > 0.01 * cells
            first.append(cu[int(np.argmax(off)) if off.any() else n - 1, 0])
        print(f"{sel}: {len(seeds)} seeds; mean |difference| time {np.nanmean(dt):.1f} s (sd {np.nanstd(dt, ddof=1):.1f}), "
              f"distance {dd.mean():.0f} cm; explored curves 1 % apart from {np.median(first):.0f} s (median; "
              f"{min(first):.0f}-{max(first):.0f})")
    return 0


def pair_lines(rows: list[dict], base: str) -> list[str]:
    """Each other variant against `base`, run by run (same class, layout and N): per class and
    over all, the pairs, the mean paired difference of T*/T (an incomplete run counts 0), how
    many runs were faster, and scipy's Wilcoxon signed-rank p (None below 6 pairs or when every
    difference is 0)."""
    from scipy import stats
    by = {(r["cls"], r["k"], r["n"], r["var"]): r for r in rows}
    L = []
    for var in sorted({r["var"] for r in rows} - {base}):
        diffs: dict = {}
        for (c, k, n, v), r in sorted(by.items()):
            o = by.get((c, k, n, var))
            if v == base and o is not None:
                diffs.setdefault(c, []).append(o["eff"] - r["eff"])
        if not diffs:
            continue
        diffs["all"] = [d for c in list(diffs) for d in diffs[c]]
        for c, d in diffs.items():
            p = stats.wilcoxon(d).pvalue if len(d) >= 6 and any(d) else None
            L.append(f"{var} - {base} {c:10s} pairs {len(d):3d}; mean T*/T difference {statistics.mean(d):+.3f}; "
                     f"faster in {sum(x > 0 for x in d)}, slower in {sum(x < 0 for x in d)}; Wilcoxon p "
                     + ("-" if p is None else f"{p:.3g}"))
    return L


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--summarise", nargs="+", metavar="STUDY_DIR", help="summarise batch studies instead")
    ap.add_argument("--paired", nargs="+", metavar="STUDY_DIR:PARAM=V",
                    help="pair batch studies' runs by seed: the first is the base")
    ap.add_argument("--chaos", nargs="+", metavar="ARG",
                    help="STUDY_A STUDY_B PARAM=V...: per seed, how far two studies' runs lie apart")
    ap.add_argument("--classes", default="corridors,maze", help="layout classes, or 'thesis' for the thesis arena")
    ap.add_argument("--robots", default="1,3")
    ap.add_argument("--runs", type=int, default=3, help="layouts (and seeds) per class")
    ap.add_argument("--variants", default=",".join(VARIANTS), help=f"of {', '.join(VARIANTS)}")
    ap.add_argument("--define", action="append", default=[], metavar="NAME=JSON",
                    help='an ad-hoc variant, e.g. k3=\'{"planner.distance_exponent": 3}\' (on the default)')
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="also write one JSON line per run here")
    a = ap.parse_args(argv)
    if a.summarise:
        return summarise(a.summarise)
    try:
        if a.paired:
            return paired(a.paired[0], a.paired[1:])
        if a.chaos:
            if len(a.chaos) < 3:
                raise ValueError("--chaos STUDY_A STUDY_B PARAM=V...")
            return chaos(a.chaos[0], a.chaos[1], a.chaos[2:])
    except ValueError as e:
        print(f"controller_screen: {e}", file=sys.stderr)
        return 2
    for d in a.define:
        name, _, spec = d.partition("=")
        try:
            VARIANTS[name] = {"controller": "default", **json.loads(spec)}
        except json.JSONDecodeError as e:
            print(f"controller_screen: --define {name}: {e}", file=sys.stderr)
            return 2
    variants = a.variants.split(",")
    if any(v not in VARIANTS for v in variants) or a.runs < 1:
        print(f"controller_screen: variants from {', '.join(VARIANTS)}, --runs >= 1", file=sys.stderr)
        return 2
    jobs = [(c, k, int(n), v) for c in a.classes.split(",") for k in range(1, a.runs + 1)
            for n in a.robots.split(",") for v in variants]
    rows = []
    with Pool(a.workers) as pool:
        for r in pool.imap_unordered(_one, jobs):
            rows.append(r)
            if a.out:
                with open(a.out, "a", encoding="utf-8") as f:
                    f.write(json.dumps(r) + "\n")
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["cls"], r["n"], r["var"]), []).append(r)
    for (cls, n, var), rs in sorted(groups.items()):
        done = [r for r in rs if r["completed"]]
        eff = statistics.median(r["eff"] for r in rs)
        print(f"{cls:10s} N={n} {var:12s} complete within 3 T*: {len(done)}/{len(rs)}; median T*/T {eff:.2f} "
              f"(incomplete runs count 0); mean explored {statistics.mean(r['explored'] for r in rs):.2f}; "
              f"escapes per run {statistics.mean(r['escapes'] for r in rs):.1f}")
    if len(variants) > 1:
        print(f"\nPaired by class, layout and N against {variants[0]} (the first of --variants):")
        print("\n".join(pair_lines(rows, variants[0])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
