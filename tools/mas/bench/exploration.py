"""Exploration benchmark (prints figures; not a test): the thesis controller and the default one
side by side, for N = 1..6 robots, on generated layouts of every difficulty class
(hil_stub.world.layouts) and on the thesis arena. Per class and N: completion within 3 T*
(T* = 649/N s, the ideal sweep of the thesis arena by N robots with the 13 cm footprint at the
base speed), the Kaplan-Meier median time to complete with its 95 % interval, and the median
efficiency T*/T, where a run not complete within 3 T* (censored at 3 T*) counts T*/T = 0; since
every censored run stops at 3 T*, that median equals T*/(KM median). Also the study's
throughput, in one process and on a local Dask cluster.

    python tools/mas/bench/exploration.py [--classes open,clutter,rooms,corridors,maze,thesis]
        [--robots 1-6] [--layouts 20] [--workers 2] [--camera] [--quick] [--out runs/bench/exploration]
    python tools/mas/bench/exploration.py --charge-sweep [--charge-robots 2-6] [--charge-seeds 10]
        [--out runs/bench/exploration-charge]

Layout k of a class runs once (seed 1) per N and controller; the thesis arena runs with seeds
1..K. 75 % completion, cameras off unless --camera. Writes every run to <out>/runs.csv (and
docs/figures/exploration_bench.csv), the plot to docs/figures/exploration_bench.png; runs are
kept in <out>/n<N>-<layouts|thesis>/runs/ (batch_sim.study's layout), so a rerun resumes.

--charge-sweep: the thesis's cell charge sweep (section 6.2.2.3, Fig. 34: agent charge 100,
cell charge c in 0.01..10; here planner.charge.q_max = c / 2) on the thesis arena, and the time
saved by the tuned charges (c = 0.1 and 0.5, the thesis's best range) against the extremes
(c = 0.01 and 10) and against every other charge, with 95 % bootstrap intervals, per robot count
and pooled over them (times divided by T*); plot docs/figures/exploration_charge_gain.png. It
keeps its runs in a folder of its own (default runs/bench/exploration-charge), resumed like the
benchmark's and redone when the presets or the code change.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import sys
import time
from dataclasses import asdict

import numpy as np
from scipy import stats as ss

T1 = 649.0                  # s, T* of one robot on the thesis arena
CONTROLLERS = ("thesis", "default")
CLASSES = ("thesis", "open", "clutter", "rooms", "corridors", "maze")
Q_KEY = "planner.charge.q_max"
CELL_CHARGES = (0.01, 0.1, 0.5, 1.0, 5.0, 10.0)      # thesis Fig. 34, agent charge 100
TUNED = (0.1, 0.5)                                   # "30 percent decrease ... at both 0.1 and 0.5"
EXTREMES = (0.01, 10.0)
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
FIGURES = os.path.join(REPO, "docs", "figures")


def tstar(n: int) -> float:
    return T1 / n


def limit(n: int) -> float:
    """3 T* to 0.1 s, a whole number of 10 Hz control steps (a censored run then stops at it)."""
    return round(3 * T1 / n, 1)


# --- statistics helpers (scipy does the arithmetic) -------------------------------------------

def efficiency(row: dict) -> float:
    """T*/T of one run; 0 for a run that did not complete within its limit."""
    t = row["time_to_complete_s"]
    return tstar(int(row["robots"])) / float(t) if row["completed"] and t else 0.0


def median_ci(values, seed: int = 0) -> tuple[float, float | None, float | None]:
    """Median and its 95 % percentile-bootstrap interval (None when the values cannot vary)."""
    x = np.sort(np.asarray(values, dtype=float))      # (the interval must not hang on the runs' order)
    if len(x) == 0:
        raise ValueError("median_ci needs at least one value")
    med = float(np.median(x))
    if len(x) < 3 or np.all(x == x[0]):
        return med, None, None
    r = ss.bootstrap((x,), np.median, vectorized=True, n_resamples=4000, method="percentile",
                     rng=np.random.default_rng(seed))
    return med, float(r.confidence_interval.low), float(r.confidence_interval.high)


def time_saving(base, tuned, seed: int = 0) -> tuple[float, float | None, float | None]:
    """Share of the mean time saved by `tuned` against `base`, 1 - mean(tuned) / mean(base), with
    its 95 % BCa bootstrap interval (independent resampling of the two samples; None when either
    sample has fewer than five values, too few for a bootstrap, or neither varies)."""
    a, b = np.sort(np.asarray(base, dtype=float)), np.sort(np.asarray(tuned, dtype=float))   # (order-free)
    if len(a) == 0 or len(b) == 0 or a.mean() <= 0:
        raise ValueError("time_saving needs positive base times and at least one tuned time")
    g = float(1 - b.mean() / a.mean())
    if len(a) < 5 or len(b) < 5 or (a.var() == 0 and b.var() == 0):
        return g, None, None
    r = ss.bootstrap((a, b), lambda x, y, axis: 1 - np.mean(y, axis=axis) / np.mean(x, axis=axis),
                     vectorized=True, n_resamples=4000, method="BCa", rng=np.random.default_rng(seed))
    lo, hi = float(r.confidence_interval.low), float(r.confidence_interval.high)
    if not (math.isfinite(lo) and math.isfinite(hi)):     # BCa degenerate (e.g. ties): percentile
        r = ss.bootstrap((a, b), lambda x, y, axis: 1 - np.mean(y, axis=axis) / np.mean(x, axis=axis),
                         vectorized=True, n_resamples=4000, method="percentile", rng=np.random.default_rng(seed))
        lo, hi = float(r.confidence_interval.low), float(r.confidence_interval.high)
    return g, lo, hi


def restricted(rows: list[dict]) -> list[float]:
    """min(T, limit) per run: a censored run counts its limit (which understates its time)."""
    return [float(r["time_to_complete_s"]) if r["completed"] else float(r["mission_time_s"]) for r in rows]


def group_figures(rows: list[dict], n: int) -> dict:
    """Completion within 3 T*, KM median with its interval, median T*/T with its interval."""
    from batch_sim import stats
    s = stats.survival(restricted(rows), [bool(r["completed"]) for r in rows], limit(n))
    eff, lo, hi = median_ci([efficiency(r) for r in rows])
    return {"runs": s.runs, "completed": s.completed, "rate": s.completion_rate, "rate_ci": s.completion_ci95,
            "km_median": s.km_median, "km_ci": s.km_median_ci95, "rmst": s.rmst, "eff": eff, "eff_ci": (lo, hi)}


# --- running ----------------------------------------------------------------------------------

def _fmt(v, f=".0f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, f)


def _studies(a, out: str) -> list[tuple[object, str]]:
    """(Study, folder) per robot count and world kind (layouts: seed 1 each; thesis: seeds 1..K).
    Layouts are generated once and copied into every robot count's folder."""
    from batch_sim.study import Study, WorldRef, prepare_worlds
    from hil_stub.world.loader import default_world_path
    common = dict(completion=0.75, camera=a.camera, sweep={"controller": list(a.controllers)})
    classes = [c for c in a.classes if c != "thesis"]
    src = os.path.join(out, "worlds-src")
    lay_refs = prepare_worlds([], [f"{c}:{a.layouts}" for c in classes], os.path.join(src, "lay")) if classes else []
    th_refs = prepare_worlds([str(default_world_path())], [], os.path.join(src, "thesis")) if "thesis" in a.classes else []
    plan = []
    for n in a.robots:
        for kind, refs, seeds in (("layouts", lay_refs, [1]), ("thesis", th_refs, list(range(1, a.layouts + 1)))):
            if not refs:
                continue
            d = os.path.join(out, f"n{n}-{kind}")
            shutil.copytree(os.path.join(src, "lay" if kind == "layouts" else "thesis"), d, dirs_exist_ok=True)
            refs_ = [WorldRef(**asdict(r)) for r in refs]
            plan.append((Study(worlds=refs_, robots=[n], seeds=seeds, time_limit_s=limit(n), **common), d))
    return plan


def preset_fingerprint(name: str) -> dict:
    """Every setting of a named configuration, as plain values (pybind structs walked by their
    attributes), so a study can tell that "default" today is not the "default" of its runs."""
    import agent_core as ac

    def plain(v):
        if isinstance(v, (bool, int, float, str)) or v is None:
            return v
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if type(v).__module__ == "agent_core" and hasattr(v, "name") and hasattr(v, "value"):
            return str(v)                                        # an enum
        attrs = [k for k in dir(v) if not k.startswith("_") and not callable(getattr(v, k))]
        return {k: plain(getattr(v, k)) for k in attrs} if attrs else str(v)

    return plain(ac.controller_preset(name))


# What a run's outcome depends on besides its key: the simulator, the map engine and the controller.
CODE_DIRS = ("sim/batch", "sim/hil_stub", "host/state_server", "host/agent_host/control", "host/agent_host/python")


def code_fingerprint() -> str | None:
    """The files of CODE_DIRS at HEAD (their blob ids, documentation left out) plus any
    uncommitted change in them, hashed; None outside a git checkout (then only the presets are
    compared)."""
    import hashlib
    import subprocess
    try:
        listing = subprocess.run(["git", "ls-tree", "-r", "HEAD", "--", *CODE_DIRS], cwd=REPO, check=True,
                                 capture_output=True, text=True).stdout
        trees = "".join(line + "\n" for line in listing.splitlines() if not line.endswith(".md"))
        diff = subprocess.run(["git", "diff", "HEAD", "--", *CODE_DIRS, ":(exclude)*.md"], cwd=REPO, check=True,
                              capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return hashlib.sha256(trees.encode() + diff).hexdigest()[:16]


def forget_changed_presets(out: str, controllers, code: str | None = None, keep=()) -> list[str]:
    """The run files are keyed by a preset's name, not by what it is nor by the code that ran
    it: drop the runs of every controller whose settings differ from those recorded in
    <out>/presets.json, and every run when the code fingerprint differs (they are run again);
    record today's. Returns the controllers whose runs were dropped. `keep`: controllers whose
    runs survive a change of code or of the recorded settings (--keep-runs: a change that cannot
    touch them, e.g. new settings they leave off; benchmark() re-runs a sample of them and stops
    unless every one comes out as stored)."""
    path = os.path.join(out, "presets.json")
    try:
        with open(path, encoding="utf-8") as f:
            old = json.load(f)
    except (OSError, ValueError):
        old = None                           # a folder from before the record: trust no preset
    now = {c: preset_fingerprint(c) for c in controllers}
    code_changed = old is not None and old.get("_code") != code
    if code_changed:
        old = {}
    changed = [c for c in controllers if c not in keep and (old is None or old.get(c) != now[c])]
    if changed and os.path.isdir(out):
        for d in sorted(os.listdir(out)):
            runs = os.path.join(out, d, "runs")
            if not os.path.isdir(runs):
                continue
            for name in os.listdir(runs):
                fp = os.path.join(runs, name)
                try:
                    with open(fp, encoding="utf-8") as f:
                        ctl = (json.load(f).get("controller") or "default")
                except (OSError, ValueError):
                    continue
                if ctl in changed:
                    os.remove(fp)
    os.makedirs(out, exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        json.dump({**(old or {}), **now, "_code": code}, f, indent=1, sort_keys=True)
    return changed


def _save(d: str, row: dict) -> None:
    os.makedirs(os.path.join(d, "runs"), exist_ok=True)
    path = os.path.join(d, "runs", f"{row['key']}.json")
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(row, f)
    os.replace(tmp, path)


def _plain(rows):
    """Rows as they are stored (a JSON round trip: a fresh run's tuples are the file's lists),
    without their wall time."""
    return sorted((json.loads(json.dumps({k: v for k, v in r.items() if k != "wall_s"})) for r in rows),
                  key=lambda r: r["key"])


def run_all(plan, a, cluster_address: str) -> tuple[list[dict], list[tuple[str, int, float]]]:
    """Every job of every study in `plan` not already in its folder, on the Dask cluster; first
    `a.throughput_runs` of them both in this process and on the cluster (throughput figures)."""
    from distributed import Client, as_completed

    from batch_sim.study import finished_runs, jobs, run_job
    todo, rows = [], []
    for study, d in plan:
        with open(os.path.join(d, "study.json"), "w", encoding="utf-8") as f:
            json.dump(asdict(study), f, indent=2)
        done = finished_runs(d)
        for j in jobs(study, d):
            (rows.append(done[j.key]) if j.key in done else todo.append((j, d)))
    print(f"{len(rows) + len(todo)} runs, {len(rows)} already done (resumed), {len(todo)} to run", flush=True)
    figures = []
    client = Client(cluster_address)
    try:
        if todo and a.throughput_runs > 0:
            # The same few runs one after another in this process, then on the cluster.
            sample = sorted(todo, key=lambda jd: (jd[0].conf["robots"] != 3, jd[0].key))[:a.throughput_runs]
            t0 = time.monotonic()
            local = [run_job(j) for j, _d in sample]
            figures.append(("this process", len(local), time.monotonic() - t0))
            t0 = time.monotonic()
            remote = client.gather([client.submit(run_job, j, pure=False) for j, _d in sample])
            figures.append((f"local Dask cluster, {a.workers} worker processes", len(remote), time.monotonic() - t0))
            if _plain(local) != _plain(remote):
                print("exploration: the same runs gave different rows in this process and on Dask", file=sys.stderr)
            for r, (_j, d) in zip(remote, sample):
                _save(d, r)
                rows.append(r)
            keys = {j.key for j, _d in sample}
            todo = [jd for jd in todo if jd[0].key not in keys]
        t0, n0 = time.monotonic(), len(todo)
        futs = {client.submit(run_job, j, pure=False): d for j, d in todo}
        for k, f in enumerate(as_completed(futs), 1):
            r = f.result()
            _save(futs[f], r)
            rows.append(r)
            if k % 10 == 0 or k == n0:
                el = time.monotonic() - t0
                print(f"  {k}/{n0} runs, {el / 60:.1f} wall min, {k / el * 60:.1f} runs/min", flush=True)
        if n0:
            figures.append((f"whole study on the cluster ({n0} runs)", n0, time.monotonic() - t0))
    finally:
        client.close()
    return rows, figures


def unrecord_presets(out: str, controllers) -> None:
    """Forget the recorded settings of `controllers` in <out>/presets.json, so that the next
    forget_changed_presets() drops their runs."""
    path = os.path.join(out, "presets.json")
    with open(path, encoding="utf-8") as f:
        rec = json.load(f)
    with open(path, "w", encoding="utf-8") as f:
        json.dump({k: v for k, v in rec.items() if k not in controllers}, f, indent=1, sort_keys=True)


def verify_kept(plan, controllers, k: int) -> bool:
    """Re-run the first k kept runs (by key) of `controllers` in this process: every row must
    come out as stored, else the kept runs are not today's code's and the benchmark stops."""
    from batch_sim.study import finished_runs, jobs, run_job
    kept = []
    for study, d in plan:
        done = finished_runs(d)
        kept += [(j, done[j.key]) for j in jobs(study, d)
                 if j.key in done and (done[j.key].get("controller") or "default") in controllers]
    sample = sorted(kept, key=lambda jr: jr[0].key)[:k]
    for j, old in sample:
        if _plain([run_job(j)]) != _plain([old]):
            print(f"exploration: kept run {j.key} ({old.get('controller')}) comes out differently with this code: "
                  "drop --keep-runs", file=sys.stderr)
            return False
    print(f"kept the runs of {', '.join(controllers)} ({len(kept)}); {len(sample)} re-run, identical", flush=True)
    return True


def _cluster(workers: int):
    import dask
    from distributed import LocalCluster
    # The workers' sampling profiler costs about a third of this Python-heavy loop (sim/batch/README.md).
    with dask.config.set({"distributed.worker.profile.enabled": False}):
        return LocalCluster(n_workers=workers, processes=True, threads_per_worker=1, dashboard_address=None)


def write_csv(rows: list[dict], path: str) -> None:
    cols = ["family", "world", "robots", "controller", Q_KEY, "seed", "completed", "time_to_complete_s",
            "mission_time_s", "limit_s", "efficiency", "explored_fraction", "total_distance_cm", "escapes",
            "wall_s", "key"]
    cols = [c for c in cols if c in ("limit_s", "efficiency") or any(c in r for r in rows)]
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in sorted(rows, key=lambda r: (r["family"], r["robots"], r.get("controller", ""), r["world"], r["seed"])):
            w.writerow({**r, "limit_s": limit(int(r["robots"])), "efficiency": round(efficiency(r), 4)})


# --- the benchmark ----------------------------------------------------------------------------

def _km(median, ci) -> str:
    """'250 (240-260)'; an end the data do not reach is 'n.r.' (fewer than half the runs done)."""
    if median is None:
        return "n.r."
    return f"{median:.0f} ({_fmt(ci[0]) if ci[0] is not None else 'n.r.'}-{_fmt(ci[1]) if ci[1] is not None else 'n.r.'})"


def _family_order(f: str):
    return (f != "thesis_arena", CLASSES.index(f) if f in CLASSES else 99, f)


def table(rows: list[dict], controllers) -> tuple[list[str], dict]:
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["family"], int(r["robots"]), r["controller"]), []).append(r)
    fams = sorted({k[0] for k in groups}, key=_family_order)
    head = "| class | N | " + " | ".join(f"{c}: complete within 3 T* | {c}: KM median s (95 % CI) | {c}: median T*/T (95 % CI)"
                                        for c in controllers) + " |"
    L = [head, "|---|---|" + "---|---|---|" * len(controllers)]
    figs = {}
    for fam in fams:
        for n in sorted({k[1] for k in groups if k[0] == fam}):
            cells = []
            for c in controllers:
                rs = groups.get((fam, n, c))
                if not rs:
                    cells += ["-", "-", "-"]
                    continue
                g = figs[(fam, n, c)] = group_figures(rs, n)
                cells += [f"{g['completed']}/{g['runs']}",
                          _km(g["km_median"], g["km_ci"]),
                          f"{g['eff']:.2f}" + (f" ({g['eff_ci'][0]:.2f}-{g['eff_ci'][1]:.2f})" if g["eff_ci"][0] is not None else "")]
            L.append(f"| {fam.replace('thesis_arena', 'thesis')} | {n} | " + " | ".join(cells) + " |")
    return L, figs


def time_to(curve, fraction: float) -> float | None:
    """First mission second at which a run's explored-cells curve [(s, fraction), ...] reaches
    `fraction`; None when it never does."""
    for t, f in curve or ():
        if f >= fraction:
            return float(t)
    return None


def _median_table(groups: dict, controllers, heads) -> list[str]:
    """A markdown table: per class (rows) and controller, the runs and the median of each of the
    values in `groups[(family, controller)]` (tuples, one column per head); [] for no groups."""
    if not groups:
        return []
    L = ["| class | " + " | ".join(f"{c}: runs | " + " | ".join(f"{c}: {h}" for h in heads) for c in controllers) + " |",
         "|---|" + ("---|" * (len(heads) + 1)) * len(controllers)]
    for fam in sorted({k[0] for k in groups}, key=_family_order):
        cells = []
        for c in controllers:
            v = np.array(groups.get((fam, c), []))
            cells += ([str(len(v))] + [f"{np.median(v[:, i]):.2f}" for i in range(len(heads))]) if len(v) \
                else ["0"] + ["-"] * len(heads)
        L.append(f"| {fam.replace('thesis_arena', 'thesis')} | " + " | ".join(cells) + " |")
    return L


def phases(rows: list[dict], controllers) -> list[str]:
    """Where the time goes: per class and controller, over every N, the medians of the time to
    explore the first half of the arena and of the time from 50 % to 75 %, both in T*, and the
    tail's share of the run (completed runs whose explored curve was recorded)."""
    groups: dict = {}
    for r in rows:
        t50 = time_to(r.get("explored_curve"), 0.5)
        if r["completed"] and r["time_to_complete_s"] and t50 is not None:
            n, t = int(r["robots"]), float(r["time_to_complete_s"])
            groups.setdefault((r["family"], r["controller"]), []).append((t50 / tstar(n), (t - t50) / tstar(n), (t - t50) / t))
    return _median_table(groups, controllers, ("0 to 50 %, T*", "50 to 75 %, T*", "tail share"))


def _cruise_cm_s() -> float:
    from hil_stub.physics.drive import CM_PER_STEP
    return 200 * CM_PER_STEP


CRUISE_CM_S = _cruise_cm_s()   # the 200 steps/s cruise on the simulator's wheels: the speed T* assumes


def distance_split(rows: list[dict], controllers) -> list[str]:
    """T*/T of each completed run is its mean speed as a share of the cruise speed divided by
    the distance all its robots drove over the ideal sweep's (T1 x cruise: 13 cm lanes with no
    overlap cover 75 % of the cells). Medians of both per class and controller, over every N."""
    groups: dict = {}
    for r in rows:
        d = r.get("total_distance_cm")
        if r["completed"] and r["time_to_complete_s"] and d:
            n, t, d = int(r["robots"]), float(r["time_to_complete_s"]), float(d)
            groups.setdefault((r["family"], r["controller"]), []).append(
                (d / (n * t * CRUISE_CM_S), d / (T1 * CRUISE_CM_S), efficiency(r)))
    return _median_table(groups, controllers, ("mean speed / cruise", "distance / ideal", "T*/T"))


def targets(figs: dict) -> list[str]:
    """The issue's targets for the default controller, per class over every N."""
    L = []
    for fam in sorted({k[0] for k in figs if k[2] == "default"}, key=_family_order):
        gs = {n: g for (f, n, c), g in figs.items() if f == fam and c == "default"}
        done = all(g["completed"] == g["runs"] for g in gs.values())
        want = 0.85 if fam == "thesis_arena" else 0.80
        low = min(gs, key=lambda n: gs[n]["eff"])
        L.append(f"- {fam.replace('thesis_arena', 'thesis')}: 100 % complete within 3 T* at every N: "
                 f"{'met' if done else 'NOT met'}; median T*/T >= {want:.2f} at every N: "
                 f"{'met' if gs[low]['eff'] >= want else 'NOT met'} (lowest {gs[low]['eff']:.2f} at N = {low})")
    return L


def plot(figs: dict, controllers, path: str, note: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fams = sorted({k[0] for k in figs}, key=_family_order)
    fig, axs = plt.subplots(2, len(fams), figsize=(3.0 * len(fams), 5.6), sharey="row", squeeze=False)
    for j, fam in enumerate(fams):
        for i, c in enumerate(controllers):
            pts = sorted((n, g) for (f, n, cc), g in figs.items() if f == fam and cc == c)
            if not pts:
                continue
            ns = np.array([n for n, _ in pts]) + (i - 0.5) * 0.12
            eff = np.array([g["eff"] for _, g in pts])
            lo = np.array([g["eff_ci"][0] if g["eff_ci"][0] is not None else g["eff"] for _, g in pts])
            hi = np.array([g["eff_ci"][1] if g["eff_ci"][1] is not None else g["eff"] for _, g in pts])
            axs[0][j].errorbar(ns, eff, yerr=[eff - lo, hi - eff], marker="o", capsize=3, label=c)
            axs[1][j].plot(ns, [g["rate"] for _, g in pts], marker="o", label=c)
        axs[0][j].axhline(0.85 if fam == "thesis_arena" else 0.80, color="grey", ls=":", lw=1)
        axs[0][j].set_title(fam.replace("thesis_arena", "thesis arena"))
        axs[1][j].set_xlabel("robots N")
        axs[0][j].set_ylim(0, 1.05)
        axs[1][j].set_ylim(0, 1.05)
    axs[0][0].set_ylabel("median T*/T (95 % CI)")
    axs[1][0].set_ylabel("complete within 3 T*")
    axs[0][0].legend(fontsize=8)
    fig.suptitle(f"Exploration benchmark: thesis vs default controller ({note})", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _presets(controllers) -> str:
    """What the named configurations were in this build (the default one changes over time)."""
    import agent_core as ac
    out = []
    for c in controllers:
        p = ac.controller_preset(c)
        geo = getattr(p.planner, "geodesic", None)
        out.append(f"{c}: stuck detection {'on' if p.stuck.enabled else 'off'}, visit gating "
                   f"{'on' if p.planner.charge.visit_gating else 'off'}, q_max {p.planner.charge.q_max:g}"
                   + (f", geodesic cell term {'on' if geo.enabled else 'off'}" if geo is not None else ""))
    return "Configurations: " + "; ".join(out)


def _throughput_lines(figures) -> list[str]:
    L = [f"Throughput ({os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end; the machine is "
         "shared, so these figures move with its load):"]
    for name, n, w in figures:
        L.append(f"- {name}: {n} runs in {w:.1f} s wall, {n / w * 60:.1f} runs per wall minute")
    return L


def finished_only(plan) -> list[dict]:
    """The runs of `plan` already in its folders (nothing is run); says what is missing."""
    from batch_sim.study import finished_runs, jobs
    rows, missing = [], {}
    for study, d in plan:
        done = finished_runs(d)
        for j in jobs(study, d):
            if j.key in done:
                rows.append(done[j.key])
            else:
                missing[j.conf["robots"]] = missing.get(j.conf["robots"], 0) + 1
    print(f"--report-only: {len(rows)} finished runs" + (
        "; missing " + ", ".join(f"{m} at N = {n}" for n, m in sorted(missing.items())) if missing else ""), flush=True)
    return rows


def benchmark(a) -> int:
    t_start = time.monotonic()
    figures = []
    if a.report_only:
        rows = finished_only(_studies(a, a.out))
    else:
        changed = forget_changed_presets(a.out, a.controllers, code_fingerprint(), a.keep_runs)
        if changed:
            print(f"presets or code changed since the runs in {a.out} (or not recorded): {', '.join(changed)}; "
                  "their runs are redone", flush=True)
        plan = _studies(a, a.out)
        kept = [c for c in a.keep_runs if c not in changed]
        if kept and not verify_kept(plan, kept, a.verify_kept):
            unrecord_presets(a.out, kept)     # the next run redoes them
            return 2
        with _cluster(a.workers) as cluster:
            rows, figures = run_all(plan, a, cluster.scheduler_address)
    rows = [r for r in rows if r["robots"] in a.robots]
    write_csv(rows, os.path.join(a.out, "runs.csv"))
    if a.csv:
        write_csv(rows, a.csv)
    size = (f"{a.layouts} layouts per class (seed 1 each), thesis arena seeds 1-{a.layouts}, N = "
            f"{','.join(map(str, a.robots))}, 75 % completion, limit 3 T*, cameras {'on' if a.camera else 'off'}")
    L, figs = table(rows, a.controllers)
    print(f"\nExploration benchmark: {size}; {len(rows)} runs. T* = 649/N s; median T*/T counts a run not "
          "complete within 3 T* as 0 (= T* / KM median); intervals 95 % (KM: lifelines; T*/T: bootstrap); n.r.: not reached within 3 T*.\n")
    print("\n".join(L))
    ph = phases(rows, a.controllers)
    if ph:
        print("\nWhere the time goes (completed runs, every N; medians): the time to explore half the arena and the "
              "time from 50 % to 75 %, in T* = 649/N s (N footprints of 13 cm at 2.58 cm/s sweep 75 % of the cells in "
              "T* with no overlap: an ideal run spends 0.67 and 0.33 T*), and "
              "the share of the run the last 25 points take.\n")
        print("\n".join(ph))
    ds = distance_split(rows, a.controllers)
    if ds:
        print("\nSpeed or path (completed runs, every N; medians): a run's T*/T is its robots' mean speed as a share "
              f"of the {CRUISE_CM_S:.2f} cm/s cruise divided by the distance they drove over the ideal sweep's "
              f"({T1:.0f} s x {CRUISE_CM_S:.2f} cm/s, whatever N).\n")
        print("\n".join(ds))
    print(f"\n{_presets(a.controllers)}")
    if "default" in a.controllers:
        print("\nTargets for the default controller:")
        print("\n".join(targets(figs)))
    print()
    print("\n".join(_throughput_lines(figures)))
    if a.plot:
        plot(figs, a.controllers, a.plot, size.split(", 75 %")[0])
        print(f"\nplot: {a.plot}; runs: {os.path.join(a.out, 'runs.csv')}" + (f", {a.csv}" if a.csv else ""))
    print(f"benchmark wall time {(time.monotonic() - t_start) / 60:.1f} min")
    return 0


# --- the charge sweep -------------------------------------------------------------------------

def charge_sweep(a) -> int:
    """The thesis's cell charge sweep at every robot count of --charge-robots: per N the table and
    the tuned charges' saving, then the saving pooled over the robot counts on times divided by
    T* = 649/N (each N weighs alike: every charge has the same seeds at every N)."""
    from batch_sim import stats
    from batch_sim.study import Study, prepare_worlds
    t_start = time.monotonic()
    changed = forget_changed_presets(a.out, a.controllers, code_fingerprint(), a.keep_runs)
    if changed:
        print(f"presets or code changed since the runs in {a.out} (or not recorded): {', '.join(changed)}; "
              "their runs are redone", flush=True)
    plan = []
    for n in a.charge_robots:
        d = os.path.join(a.out, f"charge-n{n}")
        plan.append((Study(worlds=prepare_worlds([], [], d), robots=[n], seeds=list(range(1, a.charge_seeds + 1)),
                           sweep={"controller": list(a.controllers), Q_KEY: [c / 2 for c in a.charges]},
                           completion=0.75, time_limit_s=limit(n), camera=a.camera), d))
    kept = [c for c in a.keep_runs if c not in changed]
    if kept and not verify_kept(plan, kept, a.verify_kept):
        unrecord_presets(a.out, kept)     # the next run redoes them
        return 2
    with _cluster(a.workers) as cluster:
        a.throughput_runs = 0
        rows, figures = run_all(plan, a, cluster.scheduler_address)
    cell = {c / 2: c for c in a.charges}
    by = {}
    for r in rows:
        by.setdefault((r["robots"], r["controller"], cell[r[Q_KEY]]), []).append(r)
    summ, gains = {}, {}
    for n in a.charge_robots:
        write_csv([r for r in rows if r["robots"] == n], os.path.join(a.out, f"charge-n{n}.csv"))
        print(f"\nCell charge sweep (thesis Fig. 34): thesis arena, {n} robots, {a.charge_seeds} seeds per charge and "
              f"controller, 75 % completion, limit 3 T* = {limit(n):g} s, cameras {'on' if a.camera else 'off'}; "
              "agent charge 100, q_max = c / 2. Times: restricted mean min(T, limit) +/- 95 % (a run stopped at the "
              "limit counts the limit, which understates its time), KM median.\n")
        print("| cell charge c | " + " | ".join(f"{c}: complete | {c}: mean min(T, 3 T*) s | {c}: KM median s"
                                              for c in a.controllers) + " |")
        print("|---|" + "---|---|---|" * len(a.controllers))
        for c in a.charges:
            cells = []
            for ctl in a.controllers:
                rs = by.get((n, ctl, c), [])
                s = summ[(n, ctl, c)] = stats.survival(restricted(rs), [r["completed"] for r in rs], limit(n))
                cells += [f"{s.completed}/{s.runs}", f"{s.rmst:.0f} +/- {_fmt(s.rmst_ci95)}", _fmt(s.km_median)]
            print(f"| {c:g} | " + " | ".join(cells) + " |")
    print("\nTime saved by the tuned cell charges (c = 0.1 and 0.5 pooled), 1 - mean(tuned) / mean(other), "
          "95 % BCa bootstrap; Welch interval and permutation p of the difference (batch_sim.stats.compare); "
          "'all N': times divided by T* = 649/N, pooled over the robot counts:")
    groups = list(a.charge_robots) + (["all"] if len(a.charge_robots) > 1 else [])
    for ctl in a.controllers:
        for label, base_c in (("extremes c = 0.01 and 10", EXTREMES),
                              ("every other charge", [c for c in a.charges if c not in TUNED])):
            for n in groups:
                ns = a.charge_robots if n == "all" else [n]

                def times(cs, ns=ns):
                    return [t / tstar(m) for m in ns for c in cs if c in a.charges
                            for t in restricted(by.get((m, ctl, c), []))]
                tuned, base = times(TUNED), times(base_c)
                if len(tuned) < 2 or len(base) < 2:
                    continue
                g, lo, hi = time_saving(base, tuned)
                cmp_ = stats.compare(base, tuned)
                gains[(ctl, label, n)] = (g, lo, hi)
                unit = "T*" if n == "all" else "s"
                scale = 1.0 if n == "all" else tstar(n)
                fmt = ".2f" if n == "all" else ".0f"
                print(f"- {ctl}, N = {n}, tuned vs {label}: {g * 100:.0f} % saved (95 % CI {_fmt(lo and lo * 100)} "
                      f"to {_fmt(hi and hi * 100)} %); mean {cmp_.mean_a * scale:{fmt}} -> {cmp_.mean_b * scale:{fmt}} "
                      f"{unit}, difference {cmp_.diff * scale:{fmt}} +/- {cmp_.diff_ci95 * scale:{fmt}} {unit}, "
                      f"p = {cmp_.p_value:.3g} ({len(base)} vs {len(tuned)} runs)")
    print("\nThe thesis: 25 % shorter completion times from charge tuning, 'across the variable space' (abstract, "
          "sections 1.5 and 7: no baseline or robot count named), 30 % less time at c = 0.1 and 0.5 than at the "
          "extremes (p. 100, Fig. 34; five runs per charge).")
    print("\n".join(_throughput_lines(figures)))
    if a.charge_plot:
        _charge_plot(summ, gains, a, a.charge_plot)
        print(f"\nplot: {a.charge_plot}")
    print(f"charge sweep wall time {(time.monotonic() - t_start) / 60:.1f} min")
    return 0


def _charge_plot(summ, gains, a, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ns = list(a.charge_robots)
    fig, axes = plt.subplots(1, len(a.controllers) + 1, figsize=(5 * len(a.controllers) + 5, 4.2),
                             gridspec_kw={"width_ratios": [3] * len(a.controllers) + [4]})
    for ax, ctl in zip(axes, a.controllers):
        for i, n in enumerate(ns):
            xs = [c / 100 * (1 + 0.05 * (i - len(ns) / 2)) for c in a.charges]
            ys = [summ[(n, ctl, c)].rmst / tstar(n) for c in a.charges]
            es = [summ[(n, ctl, c)].rmst_ci95 / tstar(n) if math.isfinite(summ[(n, ctl, c)].rmst_ci95) else 0
                  for c in a.charges]
            ax.errorbar(xs, ys, yerr=es, marker="o", ms=4, capsize=2, lw=1, label=f"N = {n}")
        ax.axhline(3, color="grey", ls=":", lw=1)
        ax.set(xscale="log", xlabel="cell / agent charge ratio (agent charge 100)",
               ylabel="mean min(T, 3 T*) / T*, 95 % CI", title=f"{ctl}: time to 75 %, {a.charge_seeds} seeds")
        ax.legend(fontsize=7)
    bx = axes[-1]
    groups = ns + (["all"] if len(ns) > 1 else [])
    width = 0.8 / (2 * len(a.controllers))
    k = 0
    for ctl in a.controllers:
        for label, short, hatch in (("extremes c = 0.01 and 10", "extremes", ""), ("every other charge", "others", "//")):
            vals, err_lo, err_hi, xs = [], [], [], []
            for i, n in enumerate(groups):
                if (ctl, label, n) not in gains:
                    continue
                g, lo, hi = gains[(ctl, label, n)]
                xs.append(i + (k - (2 * len(a.controllers) - 1) / 2) * width)
                vals.append(g * 100)
                err_lo.append(g * 100 - (lo if lo is not None else g) * 100)
                err_hi.append((hi if hi is not None else g) * 100 - g * 100)
            bx.bar(xs, vals, width, yerr=[err_lo, err_hi], capsize=2, hatch=hatch, alpha=0.75,
                   color=f"C{a.controllers.index(ctl)}", label=f"{ctl} vs {short}")
            k += 1
    bx.axhline(25, color="tab:red", ls="--", lw=1, label="thesis: 25 %")
    bx.axhline(30, color="tab:red", ls=":", lw=1, label="thesis: 30 % vs extremes")
    bx.axhline(0, color="black", lw=0.5)
    bx.set_xticks(range(len(groups)), [f"N = {n}" if n != "all" else "all N\n(T/T*)" for n in groups], fontsize=8)
    bx.set(ylabel="time saved by c = 0.1, 0.5 (%), 95 % CI", title="charge-tuning gain per robot count")
    bx.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- command line -----------------------------------------------------------------------------

def _counts(text: str) -> list[int]:
    out = []
    for part in filter(None, text.split(",")):
        lo, dash, hi = part.partition("-")
        out += list(range(int(lo), int(hi) + 1)) if dash else [int(lo)]
    return out


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--classes", default=",".join(CLASSES), help=f"of {', '.join(CLASSES)} (thesis: the thesis arena)")
    ap.add_argument("--robots", default="1-6", help="robot counts, e.g. 1-6 or 1,3")
    ap.add_argument("--layouts", type=int, default=20, help="K: layouts per class, and thesis-arena seeds (default 20)")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS), help="named configurations (agent_core presets)")
    ap.add_argument("--camera", action="store_true", help="cameras on (default off)")
    ap.add_argument("--keep-runs", default="", help="controllers whose runs are kept though the code or their "
                    "recorded settings changed (a sample is re-run and must match), e.g. thesis")
    ap.add_argument("--verify-kept", type=int, default=6, help="kept runs re-run to check (--keep-runs)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="Dask worker processes")
    ap.add_argument("--throughput-runs", type=int, default=4, help="runs timed in this process and on Dask")
    ap.add_argument("--quick", action="store_true", help="a smoke run: N = 3, 1 layout per class (charge sweep: 2 seeds, c = 0.1, 10); no numbers to quote")
    ap.add_argument("--out", default=None, help="work folder (default runs/bench/exploration, -quick with --quick)")
    ap.add_argument("--csv", default=None, help="all runs (default docs/figures/exploration_bench.csv; '' for none)")
    ap.add_argument("--plot", default=None, help="default docs/figures/exploration_bench.png; '' for none")
    ap.add_argument("--report-only", action="store_true",
                    help="run nothing: report the runs already in --out (an interrupted study), as they are")
    ap.add_argument("--charge-sweep", action="store_true", help="the cell charge sweep instead")
    ap.add_argument("--charge-robots", default="2-6", help="robot counts of the charge sweep, e.g. 2-6 or 3 "
                    "(one robot feels no agent charge)")
    ap.add_argument("--charge-seeds", type=int, default=10)
    ap.add_argument("--charges", default=",".join(f"{c:g}" for c in CELL_CHARGES), help="thesis cell charges c")
    ap.add_argument("--charge-plot", default=None, help="default docs/figures/exploration_charge_gain.png; '' for none")
    a = ap.parse_args(argv)
    try:
        a.classes = [c for c in a.classes.split(",") if c]
        a.robots = _counts(a.robots)
        a.charges = [float(c) for c in a.charges.split(",") if c]
        a.charge_robots = _counts(a.charge_robots)
    except ValueError as e:
        ap.error(f"bad list: {e}")
    a.controllers = [c for c in a.controllers.split(",") if c]
    a.keep_runs = [c for c in a.keep_runs.split(",") if c]
    if any(c not in a.controllers for c in a.keep_runs) or a.verify_kept < 1:
        ap.error("--keep-runs: controllers among --controllers; --verify-kept >= 1")
    bad = [c for c in a.classes if c not in CLASSES]
    if bad or not a.classes:
        ap.error(f"--classes: unknown {', '.join(bad) or '(none given)'}; choose from {', '.join(CLASSES)}")
    if not a.robots or min(a.robots) < 1 or max(a.robots) > 6 or a.layouts < 1 or a.workers < 1:
        ap.error("--robots within 1..6, --layouts >= 1, --workers >= 1")
    if (a.charge_seeds < 2 or not a.charge_robots or min(a.charge_robots) < 1 or max(a.charge_robots) > 6
            or not a.charges or min(a.charges) <= 0):
        ap.error("--charge-seeds >= 2, --charge-robots within 1..6, positive --charges")
    import agent_core as ac
    for c in a.controllers:
        try:
            ac.controller_preset(c)
        except ValueError as e:
            ap.error(f"--controllers: {e}")
    # --quick never writes into docs/ unless told to.
    for k, name in (("csv", "exploration_bench.csv"), ("plot", "exploration_bench.png"),
                    ("charge_plot", "exploration_charge_gain.png")):
        if getattr(a, k) is None:
            setattr(a, k, "" if a.quick else os.path.join(FIGURES, name))
    if a.out is None:
        a.out = "runs/bench/exploration" + ("-charge" if a.charge_sweep else "") + ("-quick" if a.quick else "")
    if a.quick:
        a.robots, a.layouts, a.charge_seeds, a.charges, a.charge_robots = [3], 1, 2, [0.1, 10.0], [3]
        a.throughput_runs = min(a.throughput_runs, 2)
    return a


def main(argv=None) -> int:
    a = parse(argv)
    return charge_sweep(a) if a.charge_sweep else benchmark(a)


if __name__ == "__main__":
    sys.exit(main())
