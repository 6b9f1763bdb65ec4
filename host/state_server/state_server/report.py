"""Reports as PNG: the thesis's metrics screen (Figure 21: trajectories, occupancy, cell charge,
visit count, average occupancy, average charge, map coverage count over time) and explored
cells versus time (Figures 44, 45, 47). Works from arrays or from a run folder.

Axes as in the thesis: arena z horizontal (0..length), arena x vertical (0..width).
"""
from __future__ import annotations

import csv
import logging
import zipfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import config as config_mod  # noqa: E402
from .coverage import completion_cells, gated_charge  # noqa: E402
from .records import SERIES_FIELDS  # noqa: E402

log = logging.getLogger("state_server")


def load_series(run_dir: Path) -> dict[str, np.ndarray]:
    """series.csv as arrays, one row per step (the last row wins after a restart)."""
    rows: dict[int, dict[str, str]] = {}
    path = Path(run_dir) / "series.csv"
    if path.exists():
        with open(path, newline="", encoding="utf-8") as f:
            for r in csv.DictReader(f):
                try:
                    rows[int(r["step"])] = r
                except (KeyError, ValueError):
                    continue
    steps = sorted(rows)
    out = {"step": np.array(steps, dtype=np.int64)}
    for k in SERIES_FIELDS[1:]:
        out[k] = np.array([float(rows[s][k]) if rows[s].get(k) not in (None, "") else np.nan
                           for s in steps], dtype=np.float64)
    return out


def load_trajectories(run_dir: Path) -> dict[int, np.ndarray]:
    """robot_id -> array of (step, x, z), one row per step."""
    per: dict[int, dict[int, tuple[float, float]]] = {}
    path = Path(run_dir) / "trajectories.csv"
    if path.exists():
        with open(path, newline="", encoding="utf-8") as f:
            for r in csv.DictReader(f):
                try:
                    per.setdefault(int(r["robot_id"]), {})[int(r["step"])] = (float(r["x"]), float(r["z"]))
                except (KeyError, ValueError):
                    continue
    return {rid: np.array([(s, *xz[s]) for s in sorted(xz)]) for rid, xz in per.items()}


def latest_snapshot(run_dir: Path) -> dict[str, np.ndarray] | None:
    """The newest readable map snapshot. An unreadable one (truncated by a kill before
    snapshots were renamed into place, or damaged) is skipped with a warning that counts them."""
    snaps = sorted((Path(run_dir) / "snapshots").glob("map-*.npz"))
    bad: list[str] = []
    out = None
    for path in reversed(snaps):
        try:
            with np.load(path, allow_pickle=False) as z:
                out = {k: z[k] for k in z.files}
            if "p" in out and "visits" in out:
                break
            raise ValueError("no p or visits array")
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
            bad.append(f"{path.name} ({type(e).__name__}: {e})")
            out = None
    if bad:
        log.warning("report: skipped %d unreadable map snapshot(s), newest first: %s",
                    len(bad), "; ".join(bad[:3]))
    return out


def metrics_screen(path: Path, *, p: np.ndarray, visits: np.ndarray, coverage_n: int,
                   series: dict[str, np.ndarray], trajectories: dict[int, np.ndarray],
                   width_cm: float, length_cm: float, title: str = "") -> Path:
    """Figure 21: the seven panels of the thesis's metrics screen plus explored cells."""
    fig = plt.figure(figsize=(12, 11.5), dpi=90, layout="constrained")
    gs = fig.add_gridspec(4, 6, height_ratios=[1.3, 1, 1, 0.9])
    extent = (0, length_cm, 0, width_cm)
    ax = fig.add_subplot(gs[0, :])
    for rid, tr in sorted(trajectories.items()):
        line, = ax.plot(tr[:, 2], tr[:, 1], lw=0.8, label=f"robot {rid}")
        ax.plot(tr[-1, 2], tr[-1, 1], "o", color=line.get_color())
    ax.set(xlim=(0, length_cm), ylim=(0, width_cm), aspect="equal", title="e-puck trajectories",
           xlabel="z (cm)", ylabel="x (cm)")
    if trajectories:
        ax.legend(loc="upper right", fontsize=7, ncol=min(len(trajectories), 6))
    panels = [(gs[1, 0:3], p, "Occupancy map", "gray", (0, 1)),
              (gs[1, 3:6], gated_charge(p, visits, coverage_n), "Cell charge (the planner's, / q_max)", "viridis", (0, 1)),
              (gs[2, 0:3], visits, "Visit count", "magma", None)]
    for spec, img, name, cmap, lim in panels:
        a = fig.add_subplot(spec)
        im = a.imshow(img, origin="lower", extent=extent, cmap=cmap,
                      vmin=lim[0] if lim else None, vmax=lim[1] if lim else None,
                      interpolation="nearest")
        a.set(title=name, xlabel="z (cm)", ylabel="x (cm)")
        fig.colorbar(im, ax=a, fraction=0.025, pad=0.02)
    steps = series.get("step", np.array([]))
    a = fig.add_subplot(gs[2, 3:6])
    a.plot(steps, series.get("explored", []), "r")
    a.set(title="Explored cells", xlabel="time step", ylabel="cells")
    for spec, key, name in ((gs[3, 0:2], "mean_occupancy", "Average occupancy"),
                            (gs[3, 2:4], "mean_charge", "Average charge"),
                            (gs[3, 4:6], "coverage_n", "Map coverage count n")):
        a = fig.add_subplot(spec)
        a.plot(steps, series.get(key, []))
        a.set(title=name, xlabel="time step")
    if title:
        fig.suptitle(title)
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def explored_plot(path: Path, series: dict[str, np.ndarray], cells: int,
                  completion: float, title: str = "") -> Path:
    """Explored cells versus time step with the completion threshold (Figs. 44, 45, 47)."""
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=90)
    ax.plot(series.get("step", []), series.get("explored", []), "b", label="explored cells")
    ax.axhline(completion_cells(cells, completion), color="r", ls="--",
               label=f"completion {completion:.0%}")
    ax.set(xlabel="time step", ylabel="explored cells", ylim=(0, cells), title=title or
           "Explored cells versus time step")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def regenerate(run_dir: str | Path, name: str = "final") -> list[Path]:
    """Rebuild the report PNGs of a run folder from its records (the integration tool calls
    this; also `python -m state_server report RUN_DIR`)."""
    run = Path(run_dir)
    if not run.is_dir():
        raise FileNotFoundError(f"run folder not found: {run}")
    cfg_path = run / "config.toml"
    cfg = config_mod.load(cfg_path if cfg_path.exists() else None)
    series = load_series(run)
    snap = latest_snapshot(run)
    rows, cols = cfg.arena.rows, cfg.arena.cols
    if snap is None:
        p, visits, n = np.full((rows, cols), 0.5), np.zeros((rows, cols), np.uint32), 0
    else:
        p, visits, n = snap["p"], snap["visits"], int(snap["coverage_n"])
    out_dir = run / "report"
    out_dir.mkdir(exist_ok=True)
    step = int(series["step"][-1]) if len(series["step"]) else 0
    return [
        metrics_screen(out_dir / f"{name}.png", p=p, visits=visits, coverage_n=n, series=series,
                       trajectories=load_trajectories(run), width_cm=cfg.arena.width_cm,
                       length_cm=cfg.arena.length_cm, title=f"{run.name}: step {step}"),
        explored_plot(out_dir / f"{name}-explored.png", series, rows * cols,
                      cfg.coverage.completion, title=f"{run.name}: explored cells"),
    ]
