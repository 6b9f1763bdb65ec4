"""Plots of a study, as the thesis draws them: time to complete and total distance versus number
of agents (Fig. 32, 33) or versus the cell/agent charge ratio (Fig. 34, 35), with the fits, and
explored cells versus time (Fig. 44)."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import stats  # noqa: E402

CHARGE_KEY = "planner.charge.q_max"


def _x_axis(study, summary):
    if CHARGE_KEY in study.sweep:
        return CHARGE_KEY, "cell charge q_max (agent charge fixed)"
    return "robots", "number of agents"


def plot_study(study, rows, summary, out_dir: str) -> list[str]:
    paths = []
    key, label = _x_axis(study, summary)
    for metric, ylabel, name in (("time", "time to complete (s)", "time"),
                                 ("distance", "total distance (cm)", "distance")):
        fig, ax = plt.subplots(figsize=(6, 4))
        groups: dict = {}
        for s in summary:
            series = s["robots"] if key != "robots" else "all"
            groups.setdefault(series, []).append(s)
        for series, ss in sorted(groups.items(), key=lambda kv: str(kv[0])):
            xs = [s[key] for s in ss if s[metric]["n"]]
            ys = [s[metric]["mean"] for s in ss if s[metric]["n"]]
            es = [s[metric]["ci95"] if np.isfinite(s[metric]["ci95"]) else 0 for s in ss if s[metric]["n"]]
            lab = f"{series} agents" if series != "all" else "mean, 95 % CI"
            ax.errorbar(xs, ys, yerr=es, marker="o", capsize=3, label=lab)
            if key == "robots" and len(set(xs)) >= 3:
                f = stats.fit_power(xs, ys)
                xx = np.linspace(min(xs), max(xs), 50)
                ax.plot(xx, f(xx), "--", label=f"power fit, R^2 {f.r2:.2f}")
        raw_x = [r[key] for r in rows if r.get("time_to_complete_s" if metric == "time" else "total_distance_cm")]
        raw_y = [r["time_to_complete_s" if metric == "time" else "total_distance_cm"] for r in rows
                 if r.get("time_to_complete_s" if metric == "time" else "total_distance_cm")]
        ax.scatter(raw_x, raw_y, s=8, c="grey", alpha=0.5, label="runs")
        if key == CHARGE_KEY:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = os.path.join(out_dir, f"{name}_vs_{'charge' if key == CHARGE_KEY else 'agents'}.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    fig, ax = plt.subplots(figsize=(6, 4))
    for r in rows:
        if r.get("explored_curve"):
            t, e = zip(*r["explored_curve"])
            ax.plot(t, np.asarray(e) * 100, lw=0.8, alpha=0.7)
    ax.axhline(study.completion * 100, color="k", ls=":", lw=1)
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("explored cells (%)")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    p = os.path.join(out_dir, "explored_vs_time.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
