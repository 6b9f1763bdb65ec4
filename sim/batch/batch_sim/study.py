"""Parametric studies: worlds (world files and generated layouts) x robot counts x controller
settings x seeds. Runs go to local worker processes or to a Dask cluster; each finished run is
written at once to runs/<key>.json, keyed by everything that determines it (world content,
configuration, seed), so an interrupted study resumes where it stopped. At the end: runs.csv,
summary.json (Table 3 over completed runs, censored time-to-complete statistics, fits) and plots.
"""
from __future__ import annotations

import csv
import hashlib
import itertools
import json
import os
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field

from . import stats
from .mission import MissionSpec, run_mission


@dataclass
class WorldRef:
    """One world of a study. `family` groups the statistics: a layout class ("maze") pools its
    layouts, a world file is its own family (its file name without the suffix)."""
    name: str                  # "thesis_arena", "maze-3"
    family: str
    file: str                  # the copy inside the study folder (worlds/ or layouts/), relative to it
    sha256: str                # of that file's bytes
    source: str | None = None  # the world file as given
    layout_class: str | None = None
    layout_seed: int | None = None


@dataclass
class Study:
    worlds: list[WorldRef]
    robots: list[int]
    seeds: list[int]
    sweep: dict[str, list[float]] = field(default_factory=dict)   # controller param -> values
    completion: float = 0.75
    time_limit_s: float = 1800.0
    camera: bool = True
    camera_every: float = 4        # control steps per camera frame (4 at 10 Hz: 2.5 Hz; may be fractional)
    camera_delay_steps: float = 0  # control steps from taking a frame to its detections
    detection_drop: float = 0.0    # share of frames whose detections are lost


@dataclass
class Job:
    key: str
    world: WorldRef
    world_text: str            # the world file, parsed on the worker (no shared disk needed)
    conf: dict                 # {"robots": n, <sweep param>: value, ...}
    seed: int
    completion: float
    time_limit_s: float
    camera: bool
    camera_every: float
    camera_delay_steps: float = 0
    detection_drop: float = 0.0


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def prepare_worlds(world_files: list[str], layout_specs: list[str], out_dir: str) -> list[WorldRef]:
    """Copy each world file into out_dir/worlds/, generate and write each layout into
    out_dir/layouts/; default (neither given): the thesis arena. Raises ValueError (WorldError)
    naming a bad file or spec."""
    from hil_stub.world import layouts
    from hil_stub.world.loader import default_world_path, load_world

    if not world_files and not layout_specs:
        world_files = [str(default_world_path())]
    refs: list[WorldRef] = []
    names: set[str] = set()
    for path in world_files:
        load_world(path)                                   # validates; raises WorldError
        with open(path, "rb") as f:
            data = f.read()
        base, ext = os.path.splitext(os.path.basename(path))
        name, k = base, 2
        while name in names:
            name, k = f"{base}_{k}", k + 1
        names.add(name)
        rel = os.path.join("worlds", name + ext)
        _write(os.path.join(out_dir, rel), data)
        refs.append(WorldRef(name, name, rel, _sha(data), source=path))
    for spec in layout_specs:
        for cls, seeds in layouts.parse_spec(spec):
            for s in seeds:
                lay = layouts.generate(cls, s)
                if lay.name in names:
                    continue
                names.add(lay.name)
                data = layouts.to_toml(lay).encode()
                rel = os.path.join("layouts", lay.name + ".toml")
                _write(os.path.join(out_dir, rel), data)
                refs.append(WorldRef(lay.name, cls, rel, _sha(data), layout_class=cls, layout_seed=s))
    return refs


def _write(path: str, data: bytes) -> None:
    """Atomic: a study killed mid-write leaves the old file or none, never half of one."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def _configs(study: Study) -> list[dict]:
    keys = sorted(study.sweep)
    out = []
    for n in study.robots:
        for combo in itertools.product(*(study.sweep[k] for k in keys)):
            out.append({"robots": n, **dict(zip(keys, combo))})
    return out


def jobs(study: Study, out_dir: str) -> list[Job]:
    out = []
    for w in study.worlds:
        with open(os.path.join(out_dir, w.file), encoding="utf-8") as f:
            text = f.read()
        for c in _configs(study):
            for s in study.seeds:
                ident = {"world_sha256": w.sha256, "conf": c, "seed": s, "completion": study.completion,
                         "time_limit_s": study.time_limit_s, "camera": study.camera,
                         "camera_every": study.camera_every}
                for k in ("camera_delay_steps", "detection_drop"):     # keyed only when set, so the
                    if getattr(study, k):                                # studies before them still resume
                        ident[k] = getattr(study, k)
                key = _sha(json.dumps(ident, sort_keys=True).encode())[:20]
                out.append(Job(key, w, text, c, s, study.completion, study.time_limit_s, study.camera,
                               study.camera_every, study.camera_delay_steps, study.detection_drop))
    return out


_heap_tuned = False


def _keep_arrays_on_the_heap() -> None:
    """A process started with a fixed malloc trim threshold (Dask's nanny sets
    MALLOC_TRIM_THRESHOLD_=65536 for its workers) loses glibc's dynamic mmap threshold: every
    map-sized array (120 x 240 doubles is 230 KB) is then mmap'd, faulted in page by page and
    unmapped again, which made each run 2.5-3.5 times as expensive. Set both thresholds to
    sizes that keep them on the heap (glibc only; elsewhere nothing to do)."""
    global _heap_tuned
    if _heap_tuned or "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return
    _heap_tuned = True
    try:
        import ctypes
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-1, 256 << 20)     # M_TRIM_THRESHOLD
        libc.mallopt(-3, 32 << 20)      # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        pass


def run_job(job: Job) -> dict:
    """One run, on whichever process or machine gets it; returns its row."""
    import tomllib

    from hil_stub.world.loader import world_from_dict
    _keep_arrays_on_the_heap()
    t0 = time.monotonic()
    text = job.world_text
    world = world_from_dict(json.loads(text) if job.world.file.endswith(".json") else tomllib.loads(text))
    ctrl = {k: v for k, v in job.conf.items() if k != "robots"}
    r = run_mission(MissionSpec(world=world, robots=job.conf["robots"], seed=job.seed, completion=job.completion,
                                time_limit_s=job.time_limit_s, camera=job.camera, camera_every=job.camera_every,
                                camera_delay_steps=job.camera_delay_steps, detection_drop=job.detection_drop,
                                controller=ctrl))
    return {"family": job.world.family, "world": job.world.name, **job.conf, "seed": job.seed,
            "completed": r.completed, "time_to_complete_s": r.time_to_complete_s,
            "mission_time_s": r.mission_time_s, "explored_fraction": r.explored_fraction,
            "total_distance_cm": r.total_distance_cm, "wheel_ratio": r.wheel_ratio,
            "prox_detections": r.prox_detections, "image_detections": r.image_detections, "escapes": r.total_escapes,
            "wall_s": round(time.monotonic() - t0, 3), "key": job.key, "explored_curve": r.explored_curve,
            "escape_events": r.escape_events}


def finished_runs(out_dir: str) -> dict[str, dict]:
    """Rows already in out_dir/runs/, by key. A file that does not parse is left to be redone."""
    d = os.path.join(out_dir, "runs")
    done = {}
    if os.path.isdir(d):
        for name in os.listdir(d):
            if not name.endswith(".json"):
                continue
            try:
                with open(os.path.join(d, name), encoding="utf-8") as f:
                    row = json.load(f)
                done[row["key"]] = row
            except (OSError, ValueError, KeyError, TypeError):
                continue
    return done


class _Local:
    """Worker processes on this machine."""

    def __init__(self, workers: int):
        self.pool = ProcessPoolExecutor(max_workers=workers)

    def submit(self, job):
        return self.pool.submit(run_job, job)

    def as_completed(self, futs):
        return as_completed(futs)

    def close(self, cancel: bool):
        self.pool.shutdown(wait=not cancel, cancel_futures=cancel)


class _Dask:
    """A Dask distributed scheduler; its workers need this repository's Python packages and the
    agent_core bindings importable (source scripts/env.sh before `dask worker`)."""

    def __init__(self, address: str):
        from distributed import Client
        try:
            self.client = Client(address, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise ValueError(f"cannot reach the Dask scheduler at {address}: {e}") from None

    def submit(self, job):
        return self.client.submit(run_job, job, pure=False)

    def as_completed(self, futs):
        from distributed import as_completed as dask_completed
        return dask_completed(futs)

    def close(self, cancel: bool):
        self.client.close()


def run_study(study: Study, out_dir: str, workers: int | None = None, progress=None,
              scheduler: str | None = None) -> list[dict]:
    """Run every world x configuration x seed not already in out_dir/runs/; returns all the
    study's rows (also written to out_dir). `progress(done, total, row, resumed)` after each run."""
    os.makedirs(os.path.join(out_dir, "runs"), exist_ok=True)
    prov = provenance()
    prov["controllers"] = controller_settings(study)
    _write(os.path.join(out_dir, "study.json"), json.dumps({**asdict(study), "provenance": prov}, indent=2).encode())
    todo = jobs(study, out_dir)
    done = finished_runs(out_dir)
    rows = [done[j.key] for j in todo if j.key in done]
    resumed = len(rows)
    pending = [j for j in todo if j.key not in done]
    if progress and resumed:
        progress(resumed, len(todo), None, resumed)
    if pending:
        ex = _Dask(scheduler) if scheduler else _Local(workers or min(len(pending), os.cpu_count() or 1))
        cancel = True
        try:
            futs = [ex.submit(j) for j in pending]
            for f in ex.as_completed(futs):
                text = json.dumps(f.result())
                row = json.loads(text)          # as a resumed study reads it back
                row["commit"] = prov["commit"]  # a resumed study may mix commits: each run says its own
                text = json.dumps(row)
                _write(os.path.join(out_dir, "runs", f"{row['key']}.json"), text.encode())
                rows.append(row)
                if progress:
                    progress(len(rows), len(todo), row, resumed)
            cancel = False
        finally:
            ex.close(cancel)
    rows.sort(key=lambda r: (r["family"], r["world"], r["robots"], *(r.get(k, 0) for k in sorted(study.sweep)),
                             r["seed"]))
    write_outputs(study, rows, out_dir, prov)
    return rows


def _group_keys(study: Study) -> list[str]:
    return ["family", "robots", *sorted(study.sweep)]


def summarise_rows(study: Study, rows: list[dict]) -> list[dict]:
    """Per family x configuration: Table 3 over completed runs (n, and the censored count
    beside it) and the censored statistics over every run."""
    keys = _group_keys(study)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    out = []
    for g, rs in sorted(groups.items()):
        done = [r for r in rs if r["completed"]]
        censored = [r for r in rs if not r["completed"]]
        limit = max([r["mission_time_s"] for r in censored], default=study.time_limit_s)
        surv = stats.survival([r["time_to_complete_s"] if r["completed"] else r["mission_time_s"] for r in rs],
                              [r["completed"] for r in rs], limit)
        out.append({**dict(zip(keys, g)), "runs": len(rs), "completed": len(done), "censored": len(censored),
                    "time": asdict(stats.summarise([r["time_to_complete_s"] for r in done])),
                    "distance": asdict(stats.summarise([r["total_distance_cm"] for r in done])),
                    "survival": asdict(surv)})
    return out


def fit_rows(study: Study, rows: list[dict]) -> list[dict]:
    """Time against agents per family (and sweep setting): AFT fits over every run, and the
    thesis's power-law and cubic fits through the completed runs' means (which leave the
    censored runs out, and say how many)."""
    sweep = sorted(study.sweep)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["family"], *(r[k] for k in sweep)), []).append(r)
    out = []
    for g, rs in sorted(groups.items()):
        counts = sorted({r["robots"] for r in rs})
        if len(counts) < 2:
            continue
        fit: dict = {"family": g[0], **dict(zip(sweep, g[1:]))}
        times = [r["time_to_complete_s"] if r["completed"] else r["mission_time_s"] for r in rs]
        for kind in ("weibull", "lognormal"):
            try:
                f = stats.fit_aft([r["robots"] for r in rs], times, [r["completed"] for r in rs], kind)
                fit[f"{kind}_aft"] = {**asdict(f), "text": f.describe()}
            except ValueError as e:
                fit[f"{kind}_aft"] = {"error": str(e)}
        means = [(n, stats.summarise([r["time_to_complete_s"] for r in rs if r["robots"] == n and r["completed"]]))
                 for n in counts]
        means = [(n, s.mean) for n, s in means if s.n]
        excluded = sum(not r["completed"] for r in rs)
        if len(means) >= 3:
            xs, ys = zip(*means)
            note = f"through the means of completed runs only; {excluded} censored runs excluded"
            fit["power"] = f"{stats.fit_power(xs, ys).describe()} ({note})"
            fit["cubic"] = f"{stats.fit_cubic(xs, ys).describe()} ({note})"
        fit["censored_excluded_from_power_and_cubic"] = excluded
        out.append(fit)
    return out


def commit_id() -> str:
    """HEAD of the repository this package runs from, with "+dirty" when tracked files differ
    from it; "unknown" outside git (an installed copy, an exported tree)."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        if not head:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance() -> dict:
    """What a study folder records of how it was made, beside the study itself (worlds, robot
    counts, seeds, sweep, limits): the commit, the command line, the time, Python and numpy."""
    import platform
    import sys

    import numpy
    return {"commit": commit_id(), "command": list(sys.argv), "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ",
            time.gmtime()), "python": platform.python_version(), "numpy": numpy.__version__}


def _plain(obj):
    """The agent_core parameter structs as JSON-ready values (enums by name)."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if type(obj).__module__ == "agent_core" and hasattr(obj, "name") and hasattr(obj, "value"):
        return obj.name
    return {k: _plain(getattr(obj, k)) for k in dir(obj) if not k.startswith("_") and not callable(getattr(obj, k))}


def controller_settings(study: Study) -> list[dict]:
    """Every controller configuration of the study resolved to all its parameters (the named
    preset with the sweep's overrides; grid sizes come from each world): what the runs used, so
    a reader needs neither the commit's C++ defaults nor the sweep syntax. Raises KeyError or
    ValueError on an unknown or invalid parameter, before any run starts."""
    from .mission import controller_params, detector_params
    out, seen = [], set()
    for c in _configs(study):
        ctrl = {k: v for k, v in c.items() if k != "robots"}
        tag = json.dumps(ctrl, sort_keys=True)
        if tag in seen:
            continue
        seen.add(tag)
        p = _plain(controller_params(ctrl, 120, 240, 1.0))
        for k in ("grid_rows", "grid_cols", "grid_cell_cm"):
            p.pop(k, None)
        out.append({"configuration": ctrl, "controller": p, "detector": _plain(detector_params(ctrl))})
    return out


def write_outputs(study: Study, rows: list[dict], out_dir: str, prov: dict | None = None) -> None:
    # (the curves and event lists stay in runs/; rows resumed from an older study may lack some columns)
    cols = list(dict.fromkeys(k for r in rows for k in r if k not in ("explored_curve", "escape_events")))
    with open(os.path.join(out_dir, "runs.csv"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    summary = summarise_rows(study, rows)
    fits = fit_rows(study, rows)
    with open(os.path.join(out_dir, "summary.json"), "w", encoding="utf-8") as f:
        prov = prov or provenance()
        commits = sorted({r.get("commit", "unknown") for r in rows})
        json.dump({"study": asdict(study), "commit": prov["commit"], "run_commits": commits, "provenance": prov,
                   "configurations": summary, "fits": fits}, f, indent=2)
    from .plots import plot_study
    plot_study(study, rows, summary, fits, out_dir)
