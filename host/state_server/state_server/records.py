"""The run folder: configuration, event log, trajectories, time series, map snapshots, metrics.

Layout (all paths relative to the run folder):
  config.toml            effective configuration        run.json      how the server was started
  events.jsonl           one JSON object per event      trajectories.csv  per-step robot poses
  series.csv             per-step metrics (Fig. 21/44)  snapshots/map-<step>.npz  p and visits
  metrics.json           final metrics                  bus[-N].mcap  bus recording
  report/                metrics screens (PNG)          journal/      crash-recovery state
Text files are appended line by line and flushed, so a killed server leaves them readable; on
restart the same folder is resumed (rows repeated after a crash are dropped by readers by step).
"""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from . import config as config_mod
from .engine import MapEngine, StepResult

SERIES_FIELDS = ["step", "stamp", "mission_time", "explored", "explored_fraction", "coverage_n",
                 "mean_occupancy", "mean_charge", "mean_visits", "filled_blobs"]
TRAJ_FIELDS = ["step", "stamp", "robot_id", "x", "z", "heading"]


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class RunFolderError(ValueError):
    """A run folder whose records cannot be read; the message names the file."""


def snapshot_state(engine: MapEngine) -> dict[str, Any]:
    """What a map snapshot holds, copied, so it can be written while the engine goes on."""
    return {"p": engine.grid.p.copy(), "visits": engine.grid.visits.copy(),
            "step": engine.step_count, "coverage_n": engine.coverage_n, "cell_cm": engine.grid.cell}


def fallback_dir(run_dir: str | Path) -> Path:
    """Where records go when the run folder cannot be written (disk full, read-only): a folder
    in the system temp directory named after the run folder. The integration tool computes the
    same path, so the server's metrics.json and the tool's summary.json end up side by side."""
    import hashlib
    import tempfile
    full = os.path.abspath(os.fspath(run_dir))
    tag = hashlib.sha1(full.encode("utf-8", "surrogateescape")).hexdigest()[:8]
    name = os.path.basename(full.rstrip(os.sep)) or "run"
    return Path(tempfile.gettempdir()) / "epuck-mas-fallback" / f"{name}-{tag}"


def write_fallback(run_dir: str | Path, filename: str, text: str) -> Path:
    """Write one file into fallback_dir(run_dir); returns its path (OSError if that fails too)."""
    d = fallback_dir(run_dir)
    d.mkdir(parents=True, exist_ok=True)
    path = d / filename
    _atomic_write(path, text)
    return path


def load_run_info(run_dir: str | Path) -> dict[str, Any]:
    """run.json of a run folder; RunFolderError when it is missing, unreadable or not a JSON
    object (a corrupt run folder must not yield an empty report)."""
    path = Path(run_dir) / "run.json"
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise RunFolderError(f"not a run folder (no run.json): {run_dir}") from None
    except OSError as e:
        raise RunFolderError(f"cannot read {path}: {e.strerror}") from None
    try:
        info = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise RunFolderError(f"{path} is corrupt (not JSON: {e})") from None
    if not isinstance(info, dict):
        raise RunFolderError(f"{path} is corrupt (a JSON {type(info).__name__}, not an object)")
    return info


class _CsvAppender:
    def __init__(self, path: Path, fields: list[str]):
        new = not path.exists() or path.stat().st_size == 0
        self._f = open(path, "a", newline="", encoding="utf-8")
        self._w = csv.writer(self._f)
        if new:
            self._w.writerow(fields)
            self._f.flush()

    def rows(self, rows: list[list[Any]]) -> None:
        self._w.writerows(rows)
        self._f.flush()

    def close(self) -> None:
        self._f.close()


class RunRecords:
    def __init__(self, run_dir: str | Path):
        self.dir = Path(run_dir)
        for sub in ("", "snapshots", "report", "journal"):
            (self.dir / sub).mkdir(parents=True, exist_ok=True)
        for part in (self.dir / "snapshots").glob(".map-*.npz.part"):
            part.unlink(missing_ok=True)      # a snapshot being written when the server died
        self._series = _CsvAppender(self.dir / "series.csv", SERIES_FIELDS)
        self._traj = _CsvAppender(self.dir / "trajectories.csv", TRAJ_FIELDS)
        self._events = open(self.dir / "events.jsonl", "a", encoding="utf-8")

    @property
    def journal_dir(self) -> Path:
        return self.dir / "journal"

    @property
    def report_dir(self) -> Path:
        return self.dir / "report"

    def next_mcap_path(self) -> Path:
        """bus.mcap for the first start, bus-1.mcap, bus-2.mcap ... after restarts."""
        p = self.dir / "bus.mcap"
        k = 0
        while p.exists():
            k += 1
            p = self.dir / f"bus-{k}.mcap"
        return p

    def write_config(self, cfg: config_mod.Config, run_info: dict[str, Any]) -> None:
        _atomic_write(self.dir / "config.toml", config_mod.dumps(cfg))
        _atomic_write(self.dir / "run.json", json.dumps(run_info, indent=2, sort_keys=True))

    def event(self, record: dict[str, Any]) -> None:
        self._events.write(json.dumps(record, sort_keys=True) + "\n")
        self._events.flush()

    def step(self, r: StepResult, stamp: float, mission_time: float,
             poses: list[tuple[int, float, float, float]]) -> None:
        self._series.rows([[r.step, f"{stamp:.6f}", f"{mission_time:.4f}", r.explored,
                            f"{r.explored_fraction:.6f}", r.coverage_n, f"{r.mean_occupancy:.6f}",
                            f"{r.mean_charge:.6f}", f"{r.mean_visits:.4f}",
                            r.fill.filled if r.fill else ""]])
        if poses:
            self._traj.rows([[r.step, f"{stamp:.6f}", rid, f"{x:.3f}", f"{z:.3f}", f"{h:.5f}"]
                             for rid, x, z, h in poses])

    def snapshot(self, engine: MapEngine, stamp: float) -> Path:
        return self.snapshot_arrays(snapshot_state(engine), stamp)

    def snapshot_arrays(self, state: dict[str, Any], stamp: float) -> Path:
        """Write a snapshot from snapshot_state() (a copy taken between steps)."""
        path = self.dir / "snapshots" / f"map-{int(state['step']):06d}.npz"
        # Written aside and renamed, so a server killed mid-write leaves no half snapshot under
        # the name readers glob (not fsynced: a power loss costs a snapshot, the journal has it).
        tmp = path.with_name("." + path.name + ".part")
        with open(tmp, "wb") as f:
            np.savez_compressed(f, p=state["p"], visits=state["visits"],
                                step=np.array(state["step"]), stamp=np.array(stamp),
                                coverage_n=np.array(state["coverage_n"]),
                                cell_cm=np.array(state["cell_cm"]))
        os.replace(tmp, path)
        return path

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        _atomic_write(self.dir / "metrics.json", json.dumps(metrics, indent=2, sort_keys=True))

    def close(self) -> None:
        self._series.close()
        self._traj.close()
        self._events.close()


def build_metrics(*, engine: MapEngine, telemetry: dict[int, Any], start_stamp: float | None,
                  complete_stamp: float | None, end_stamp: float, rejects: dict[str, int],
                  extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run metrics of ALGORITHMS.md: time to complete, per-robot and total wheel distance,
    proximity and image detections, left/right wheel distance ratio (from the latest telemetry,
    whose counters are cumulative), plus what the server itself applied."""
    robots: dict[str, Any] = {}
    tot = {"distance_cm": 0.0, "path_length_cm": 0.0, "prox_detections": 0, "image_detections": 0}
    ids = sorted(set(telemetry) | set(engine.detections))
    for rid in ids:
        t = telemetry.get(rid)
        d = engine.detections.get(rid)
        row: dict[str, Any] = {"server_prox_entries": d.prox if d else 0,
                               "server_camera_entries": d.camera if d else 0}
        if t is not None:
            left, right = abs(t.dist_left), abs(t.dist_right)
            row.update({
                "dist_left_cm": left, "dist_right_cm": right,
                "distance_cm": (left + right) / 2.0, "path_length_cm": t.path_length,
                "wheel_ratio_lr": (left / right) if right > 0 else None,
                "prox_detections": t.prox_detections, "image_detections": t.image_detections,
                "images": t.images, "link_errors": t.link_errors, "control_steps": t.steps})
            tot["distance_cm"] += row["distance_cm"]
            tot["path_length_cm"] += t.path_length
            tot["prox_detections"] += t.prox_detections
            tot["image_detections"] += t.image_detections
        robots[str(rid)] = row
    ratios = [r["wheel_ratio_lr"] for r in robots.values() if r.get("wheel_ratio_lr")]
    out = {
        "steps": engine.step_count,
        "explored_cells": engine.explored, "explored_fraction": engine.explored_fraction,
        "cells": engine.total_cells, "completion_cells": engine.threshold_cells,
        "coverage_n": engine.coverage_n, "completed": complete_stamp is not None,
        "completed_step": engine.completed_step,
        "time_to_complete_s": (complete_stamp - start_stamp)
        if complete_stamp is not None and start_stamp is not None else None,
        "mission_time_s": (end_stamp - start_stamp) if start_stamp is not None else 0.0,
        "robots": robots, "total": tot,
        "mean_wheel_ratio_lr": float(np.mean(ratios)) if ratios else None,
        "rejects": dict(sorted(rejects.items())),
    }
    if extra:
        out.update(extra)
    return out
