"""The map engine: one server step in the thesis's order (Appendix B main loop), free of any I/O
so the batch simulator can step it in-process and the service can journal its inputs.

Step k: (1) footprint free-space update from each robot's latest valid pose, (2) queued
observations in arrival order, (3) object fill when k % fill.every_steps == 0, (4) explored
cells, coverage count n and the completion test.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import coverage
from .config import Config
from .fill import FillResult, object_fill
from .grid import OccupancyGrid
from .update import SENSOR_CAMERA, SENSOR_FREE, SENSOR_PROX, make_model

SENSORS = (SENSOR_PROX, SENSOR_CAMERA, SENSOR_FREE)


@dataclass
class RobotPose:
    """Latest pose of one robot: x, z in cm (arena frame), heading rad, stamp mission s."""
    x: float
    z: float
    heading: float
    valid: bool
    stamp: float


@dataclass
class StepResult:
    step: int
    explored: int               # explored cells after this step
    explored_fraction: float    # explored / cells
    coverage_n: int             # map coverage count n (eq. 4-11)
    mean_occupancy: float
    mean_charge: float
    mean_visits: float
    footprints: int             # robots whose footprint was applied
    observations: int           # observation entries applied
    fill: FillResult | None
    completed_now: bool         # this step crossed the completion threshold


@dataclass
class Pending:
    robot_id: int
    entries: list[tuple[int, int, int]]  # (sensor, i, j)


@dataclass
class DetectionCounts:
    prox: int = 0
    camera: int = 0
    free: int = 0


class MapEngine:
    """Owns the grid and everything needed to reproduce it from its inputs.
    Not thread-safe: the service serialises access with its own lock."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.grid = OccupancyGrid(cfg.arena)
        self.model = make_model(cfg)
        self.poses: dict[int, RobotPose] = {}
        self.pending: list[Pending] = []
        self.step_count = 0
        self.coverage_n = 0
        self.explored = 0
        self.completed_step: int | None = None
        self.detections: dict[int, DetectionCounts] = {}
        self.total_cells = self.grid.cells
        self.threshold_cells = coverage.completion_cells(self.total_cells, cfg.coverage.completion)

    # --- inputs -----------------------------------------------------------------------
    def set_pose(self, robot_id: int, x: float, z: float, heading: float, valid: bool,
                 stamp: float) -> None:
        """Latest pose. An invalid (untracked) pose keeps the last valid position but is never
        used for a footprint."""
        if valid:
            self.poses[robot_id] = RobotPose(x, z, heading, True, stamp)
        elif robot_id in self.poses:
            self.poses[robot_id].valid = False

    def footprint_poses(self, now: float | None = None) -> list[tuple[int, float, float]]:
        """(robot_id, x, z) of every valid pose not older than server.pose_timeout_s."""
        out = []
        for rid in sorted(self.poses):
            p = self.poses[rid]
            if not p.valid:
                continue
            if now is not None and now - p.stamp > self.cfg.server.pose_timeout_s:
                continue
            out.append((rid, p.x, p.z))
        return out

    def queue_observation(self, robot_id: int, entries) -> list[str]:
        """Queue entries (sensor, x, z) (or objects with .sensor, .x, .z) for the next step.
        Returns a reject reason per entry dropped ('out_of_arena', 'bad_value')."""
        cells: list[tuple[int, int, int]] = []
        rejects: list[str] = []
        for e in entries:
            sensor, x, z = (e.sensor, e.x, e.z) if hasattr(e, "sensor") else e
            if sensor not in SENSORS:
                rejects.append("bad_value")
                continue
            c = self.grid.cell_of(float(x), float(z))
            if c is None:
                rejects.append("out_of_arena")
                continue
            cells.append((int(sensor), c[0], c[1]))
        if cells:
            self.pending.append(Pending(robot_id, cells))
        return rejects

    # --- the step -----------------------------------------------------------------------
    def step(self, poses: list[tuple[int, float, float]] | None = None,
             now: float | None = None, summary: bool = True) -> StepResult:
        """Run one server step. `poses` overrides the latest-pose table (journal replay and
        the batch simulator pass them explicitly). summary=False leaves the map means (mean
        occupancy, charge, visits: the metrics records) NaN, which the batch does not use."""
        self.step_count += 1
        if poses is None:
            poses = self.footprint_poses(now)
        g = self.grid
        applied_fp = 0
        for _rid, x, z in poses:
            c = g.cell_of(x, z)
            if c is not None:
                self.model.footprint(g, c[0], c[1])
                applied_fp += 1
        applied_obs = 0
        for item in self.pending:
            counts = self.detections.setdefault(item.robot_id, DetectionCounts())
            for sensor, i, j in item.entries:
                self.model.observe(g, sensor, i, j)
                applied_obs += 1
                if sensor == SENSOR_PROX:
                    counts.prox += 1
                elif sensor == SENSOR_CAMERA:
                    counts.camera += 1
                else:
                    counts.free += 1
        self.pending.clear()
        fill = None
        fc = self.cfg.fill
        if fc.enabled and self.step_count % fc.every_steps == 0:
            fill = object_fill(g.p, fc, self.model.fill_value(fc.fill_value))
        self.explored = coverage.explored_count(g.p, self.cfg.coverage)
        self.coverage_n = coverage.coverage_count(g.visits, self.cfg.coverage.visit_fraction)
        completed_now = False
        if self.completed_step is None and self.explored > self.threshold_cells:
            self.completed_step = self.step_count
            completed_now = True
        nan = float("nan")
        return StepResult(
            step=self.step_count, explored=self.explored,
            explored_fraction=self.explored / self.total_cells, coverage_n=self.coverage_n,
            mean_occupancy=float(g.p.mean()) if summary else nan,
            mean_charge=float(coverage.gated_charge(g.p, g.visits, self.coverage_n).mean()) if summary else nan,
            mean_visits=float(g.visits.mean()) if summary else nan, footprints=applied_fp,
            observations=applied_obs, fill=fill, completed_now=completed_now)

    @property
    def explored_fraction(self) -> float:
        return self.explored / self.total_cells

    # --- state for checkpoints -------------------------------------------------------------
    def state_arrays(self) -> dict[str, np.ndarray]:
        det = sorted(self.detections.items())
        return {
            "p": self.grid.p.copy(), "visits": self.grid.visits.copy(),
            "step": np.array(self.step_count, dtype=np.int64),
            "completed_step": np.array(-1 if self.completed_step is None else self.completed_step,
                                       dtype=np.int64),
            "detections": np.array([[r, d.prox, d.camera, d.free] for r, d in det],
                                   dtype=np.int64).reshape(-1, 4),
        }

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        self.grid.load_arrays(arrays["p"], arrays["visits"])
        self.step_count = int(arrays["step"])
        cs = int(arrays["completed_step"])
        self.completed_step = None if cs < 0 else cs
        self.detections = {int(r): DetectionCounts(int(a), int(b), int(c))
                           for r, a, b, c in arrays["detections"]}
        self.explored = coverage.explored_count(self.grid.p, self.cfg.coverage)
        self.coverage_n = coverage.coverage_count(self.grid.visits, self.cfg.coverage.visit_fraction)
