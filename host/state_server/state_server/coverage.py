"""Coverage and completion: explored cells (p < 0.4 or p > 0.6), the completion test of
Appendix B (explored cells > fraction of all cells), the map coverage count n of eq. 4-11, and
the cell charge used for the metrics screen (Fig. 10 left, tent function)."""
from __future__ import annotations

import math

import numpy as np

from .config import CoverageConfig


def explored_mask(p: np.ndarray, cfg: CoverageConfig) -> np.ndarray:
    return (p < cfg.free_below) | (p > cfg.occupied_above)


def explored_count(p: np.ndarray, cfg: CoverageConfig) -> int:
    return int(np.count_nonzero(explored_mask(p, cfg)))


def completion_cells(cells: int, fraction: float) -> int:
    """Explored cells that must be exceeded: 21,600 of 28,800 at 75 % (Appendix B uses '>')."""
    return int(math.floor(cells * fraction + 1e-9))


def is_complete(explored: int, cells: int, fraction: float) -> bool:
    return explored > completion_cells(cells, fraction)


def coverage_count(visits: np.ndarray, fraction: float) -> int:
    """n: the largest k such that at least `fraction` of the cells were sampled >= k times
    (0 until that fraction has been sampled once)."""
    flat = visits.ravel()
    need = int(math.ceil(flat.size * fraction - 1e-9))
    if need <= 0:
        return int(flat.max(initial=0))
    # The need-th largest visit count: exactly `need` cells (or more) are at or above it, i.e.
    # the kth smallest. Counts are small integers, so a histogram finds it in one pass
    # (np.partition took 1.3 ms a step on the 120 x 240 map, most of a batch step).
    kth = flat.size - need
    below = np.cumsum(np.bincount(flat.astype(np.intp, copy=False)))
    return int(np.searchsorted(below, kth, side="right"))


def cell_charge(p: np.ndarray, q_max: float = 1.0) -> np.ndarray:
    """Tent charge, highest at p = 0.5, zero at 0 and 1: q = q_max * 2 * min(p, 1 - p)."""
    return q_max * 2.0 * np.minimum(p, 1.0 - p)


def gated_charge(p: np.ndarray, visits: np.ndarray, n: int, q_max: float = 1.0) -> np.ndarray:
    """Eq. 4-11 as the metrics screen shows it: charge while V <= n, zero once V > n."""
    q = cell_charge(p, q_max)
    if n > 0:
        q = np.where(visits > n, 0.0, q)
    return q
