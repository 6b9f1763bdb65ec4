"""Parametric studies: a grid of configurations (robots x controller settings) times seeds, run
in parallel worker processes, written as CSV and JSON with per-configuration statistics and the
thesis's plots (time and distance versus agents and versus cell/agent charge ratio)."""
from __future__ import annotations

import csv
import itertools
import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field

from . import stats
from .mission import MissionSpec, run_mission


@dataclass
class Study:
    world_file: str | None
    robots: list[int]
    seeds: list[int]
    sweep: dict[str, list[float]] = field(default_factory=dict)   # controller param -> values
    completion: float = 0.75
    time_limit_s: float = 1800.0
    camera: bool = True
    camera_every: int = 4          # control steps per camera frame (4 at 10 Hz: 2.5 Hz)


def _configs(study: Study) -> list[dict]:
    keys = sorted(study.sweep)
    out = []
    for n in study.robots:
        for combo in itertools.product(*(study.sweep[k] for k in keys)):
            out.append({"robots": n, **dict(zip(keys, combo))})
    return out


def _one(job: tuple[str | None, dict, int, float, float, bool, int]) -> dict:
    from hil_stub.world.loader import default_world, load_world
    world_file, conf, seed, completion, limit, camera, camera_every = job
    world = load_world(world_file) if world_file else default_world()
    ctrl = {k: v for k, v in conf.items() if k != "robots"}
    r = run_mission(MissionSpec(world=world, robots=conf["robots"], seed=seed, completion=completion,
                                time_limit_s=limit, camera=camera, camera_every=camera_every,
                                controller=ctrl))
    return {**conf, "seed": seed, "completed": r.completed, "time_to_complete_s": r.time_to_complete_s,
            "mission_time_s": r.mission_time_s, "explored_fraction": r.explored_fraction,
            "total_distance_cm": r.total_distance_cm, "wheel_ratio": r.wheel_ratio,
            "prox_detections": r.prox_detections, "image_detections": r.image_detections,
            "explored_curve": r.explored_curve}


def run_study(study: Study, out_dir: str, workers: int | None = None, progress=None) -> list[dict]:
    """Run every configuration x seed; returns the rows (also written to out_dir)."""
    os.makedirs(out_dir, exist_ok=True)
    jobs = [(study.world_file, c, s, study.completion, study.time_limit_s, study.camera, study.camera_every)
            for c in _configs(study) for s in study.seeds]
    rows: list[dict] = []
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futs = [pool.submit(_one, j) for j in jobs]
        for f in as_completed(futs):
            rows.append(f.result())
            if progress:
                progress(len(rows), len(jobs), rows[-1])
    rows.sort(key=lambda r: (r["robots"], *(r.get(k, 0) for k in sorted(study.sweep)), r["seed"]))
    write_outputs(study, rows, out_dir)
    return rows


def summarise_rows(study: Study, rows: list[dict]) -> list[dict]:
    keys = ["robots", *sorted(study.sweep)]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    out = []
    for g, rs in sorted(groups.items()):
        t = stats.summarise([r["time_to_complete_s"] for r in rs])
        d = stats.summarise([r["total_distance_cm"] for r in rs])
        out.append({**dict(zip(keys, g)), "runs": len(rs), "completed": sum(r["completed"] for r in rs),
                    "time": asdict(t), "distance": asdict(d)})
    return out


def write_outputs(study: Study, rows: list[dict], out_dir: str) -> None:
    cols = [k for k in rows[0] if k != "explored_curve"] if rows else []
    with open(os.path.join(out_dir, "runs.csv"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    summary = summarise_rows(study, rows)
    fits = {}
    by_n = [(s["robots"], s["time"]["mean"]) for s in summary if s["time"]["n"]]
    if len({n for n, _ in by_n}) >= 3 and not study.sweep:
        xs, ys = zip(*by_n)
        fits = {"power": stats.fit_power(xs, ys).describe(), "cubic": stats.fit_cubic(xs, ys).describe()}
    with open(os.path.join(out_dir, "summary.json"), "w", encoding="utf-8") as f:
        json.dump({"study": asdict(study), "configurations": summary, "fits": fits}, f, indent=2)
    from .plots import plot_study
    plot_study(study, rows, summary, out_dir)
