"""Map update models: `increment` (the thesis's Appendix B code, the default) and `bayes`
(equation 3-1 in log-odds form, per-sensor likelihoods, clamped so the map stays responsive)."""
from __future__ import annotations

import math

import numpy as np

from .config import BayesConfig, Config, SensorModel, UpdateConfig
from .grid import OccupancyGrid

SENSOR_PROX = 1
SENSOR_CAMERA = 2
SENSOR_FREE = 3


class UpdateModel:
    """Common interface. Cells are (row i along x, column j along z), already inside the grid."""

    def __init__(self, ucfg: UpdateConfig):
        self.ucfg = ucfg

    def footprint(self, grid: OccupancyGrid, i: int, j: int) -> None:
        """Free space from localisation: the robot's (2h+1)^2 square this step."""
        win = grid.window(i, j, self.ucfg.footprint_half)
        self._free_window(grid, win, footprint=True)
        grid.visits[win] += 1

    def observe(self, grid: OccupancyGrid, sensor: int, i: int, j: int) -> None:
        if sensor == SENSOR_PROX:
            win = (slice(i, i + 1), slice(j, j + 1))
            self._hit_window(grid, win, camera=False)
        elif sensor == SENSOR_CAMERA:
            win = grid.window(i, j, self.ucfg.camera_half)
            self._hit_window(grid, win, camera=True)
        elif sensor == SENSOR_FREE:
            win = (slice(i, i + 1), slice(j, j + 1))
            self._free_window(grid, win, footprint=False)
        else:
            raise ValueError(f"unknown sensor {sensor}")
        if self.ucfg.count_visits_from_hits:
            grid.visits[win] += 1

    def fill_value(self, value: float) -> float:
        return value

    def _free_window(self, grid, win, footprint: bool) -> None:
        raise NotImplementedError

    def _hit_window(self, grid, win, camera: bool) -> None:
        raise NotImplementedError


class IncrementModel(UpdateModel):
    """Appendix B: footprint cells lose `footprint_delta` per step, floored at 0; a hit adds
    `hit_delta` only if the cell is <= `hit_ceiling` (0.9, so the map tops out at 1.0)."""

    def _free_window(self, grid, win, footprint: bool) -> None:
        delta = self.ucfg.footprint_delta if footprint else self.ucfg.free_delta
        w = grid.p[win]
        np.maximum(w - delta, 0.0, out=w)

    def _hit_window(self, grid, win, camera: bool) -> None:
        w = grid.p[win]
        # Literal rule of the thesis code (float64 as in MATLAB); the clip only guards rounding.
        np.minimum(np.where(w <= self.ucfg.hit_ceiling, w + self.ucfg.hit_delta, w), 1.0, out=w)


def logit(p: float | np.ndarray):
    return np.log(p / (1.0 - p))


def expit(l: float | np.ndarray):
    return 1.0 / (1.0 + np.exp(-l))


class BayesModel(UpdateModel):
    """Equation 3-1, P(A|B) = P(B|A)P(A) / (P(B|A)P(A) + P(B|~A)P(~A)), applied as a log-odds
    sum: a report "occupied" adds log(detect / false_pos), a report "free" (footprint, free
    claim) adds log((1 - detect) / (1 - false_pos)). Probabilities are clamped to
    [p_min, p_max] after each update."""

    def __init__(self, ucfg: UpdateConfig, bcfg: BayesConfig):
        super().__init__(ucfg)
        self.bcfg = bcfg
        self.l_min = float(logit(bcfg.p_min))
        self.l_max = float(logit(bcfg.p_max))

    @staticmethod
    def occupied_step(s: SensorModel) -> float:
        return math.log(s.detect / s.false_pos)

    @staticmethod
    def free_step(s: SensorModel) -> float:
        return math.log((1.0 - s.detect) / (1.0 - s.false_pos))

    def _apply(self, grid, win, dl: float) -> None:
        w = grid.p[win]
        pc = np.clip(w, 1e-12, 1.0 - 1e-12)
        w[...] = expit(np.clip(logit(pc) + dl, self.l_min, self.l_max))

    def _free_window(self, grid, win, footprint: bool) -> None:
        s = self.bcfg.footprint if footprint else self.bcfg.free
        self._apply(grid, win, self.free_step(s))

    def _hit_window(self, grid, win, camera: bool) -> None:
        s = self.bcfg.camera if camera else self.bcfg.proximity
        self._apply(grid, win, self.occupied_step(s))

    def fill_value(self, value: float) -> float:
        return min(max(value, self.bcfg.p_min), self.bcfg.p_max)


def make_model(cfg: Config) -> UpdateModel:
    if cfg.update.model == "bayes":
        return BayesModel(cfg.update, cfg.bayes)
    return IncrementModel(cfg.update)
