"""Plots of a study, as the thesis draws them: time to complete and total distance versus number
of agents (Fig. 32, 33) or versus the cell/agent charge ratio (Fig. 34, 35), and explored cells
versus time (Fig. 44). Time is drawn with its censoring: the Kaplan-Meier median and the
restricted mean with their intervals, runs stopped at the limit as crosses, the AFT fit's median."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

CHARGE_KEY = "planner.charge.q_max"


def _x_axis(study):
    if CHARGE_KEY in study.sweep:
        return CHARGE_KEY, "cell charge q_max (agent charge fixed)"
    return "robots", "number of agents"


def _series(study, key, s) -> str:
    """Everything but the x axis names a series: family, and agents or the other settings."""
    parts = [s["family"]] + ([f"{s['robots']} agents"] if key != "robots" else [])
    return ", ".join(parts + [f"{k}={s[k] if isinstance(s[k], str) else format(s[k], 'g')}"
                              for k in sorted(study.sweep) if k != key])


def _best_aft(fit: dict):
    ok = [fit[k] for k in ("weibull_aft", "lognormal_aft") if k in fit and "error" not in fit[k]]
    return min(ok, key=lambda f: f["aic"]) if ok else None


def _time_plot(ax, study, rows, summary, fits, key):
    groups: dict = {}
    for s in summary:
        groups.setdefault(_series(study, key, s), []).append(s)
    for i, (series, ss) in enumerate(sorted(groups.items())):
        colour = f"C{i % 10}"
        med = [(s[key], s["survival"]) for s in ss if s["survival"]["km_median"] is not None]
        if med:
            xs = [x for x, _ in med]
            ys = [v["km_median"] for _, v in med]
            lo = [y - (v["km_median_ci95"][0] if v["km_median_ci95"][0] is not None else y) for (_, v), y in zip(med, ys)]
            hi = [(v["km_median_ci95"][1] if v["km_median_ci95"][1] is not None else v["limit"]) - y
                  for (_, v), y in zip(med, ys)]
            ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", color=colour, capsize=3,
                        label=f"{series}: Kaplan-Meier median, 95 % CI")
        xs = [s[key] for s in ss]
        ax.errorbar([x * 1.02 for x in xs], [s["survival"]["rmst"] for s in ss],
                    yerr=[np.nan_to_num(s["survival"]["rmst_ci95"]) for s in ss], marker="s", mfc="none",
                    ls=":", color=colour, capsize=2, label=f"{series}: restricted mean")
        if key == "robots":
            fam = ss[0]["family"]
            fit = next((f for f in fits if f["family"] == fam and all(f.get(k) == ss[0][k] for k in study.sweep)),
                       None)
            best = _best_aft(fit) if fit else None
            if best:
                xx = np.linspace(min(xs), max(xs), 50)
                ax.plot(xx, best["a"] * xx ** best["b"], "--", color=colour, lw=1,
                        label=f"{series}: {best['kind']} AFT median, N^{best['b']:.2f}")
    done = [r for r in rows if r["completed"]]
    cens = [r for r in rows if not r["completed"]]
    ax.scatter([r[key] for r in done], [r["time_to_complete_s"] for r in done], s=8, c="grey", alpha=0.5,
               label="completed runs")
    if cens:
        ax.scatter([r[key] for r in cens], [r["mission_time_s"] for r in cens], s=18, c="red", marker="x",
                   label=f"stopped at the limit ({len(cens)})")


def plot_study(study, rows, summary, fits, out_dir: str) -> list[str]:
    paths = []
    key, label = _x_axis(study)
    suffix = "charge" if key == CHARGE_KEY else "agents"
    for metric, ylabel in (("time", "time to complete (mission s)"), ("distance", "total distance (cm)")):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        if metric == "time":
            _time_plot(ax, study, rows, summary, fits, key)
        else:
            groups: dict = {}
            for s in summary:
                groups.setdefault(_series(study, key, s), []).append(s)
            for series, ss in sorted(groups.items()):
                ss = [s for s in ss if s["distance"]["n"]]
                ax.errorbar([s[key] for s in ss], [s["distance"]["mean"] for s in ss],
                            yerr=[np.nan_to_num(s["distance"]["ci95"]) for s in ss], marker="o", capsize=3,
                            label=f"{series}: mean of completed runs, 95 % CI")
        if key == CHARGE_KEY:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        p = os.path.join(out_dir, f"{metric}_vs_{suffix}.png")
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
