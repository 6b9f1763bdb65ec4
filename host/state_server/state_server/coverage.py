"""Coverage and completion: explored cells (p < 0.4 or p > 0.6), the completion test of
Appendix B (explored cells > fraction of all cells), the map coverage count n of eq. 4-11, and
the cell charge of the metrics screen (Fig. 21), computed by the planner's own code (the agent
host's C++ library through the agent_core bindings), so the screen shows what robots are
attracted by."""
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


def charge_params(q_max: float = 1.0, visit_gating: bool | None = None, controller: str = "default"):
    """The charge curve of the named controller configuration (agent_core.controller_preset) with
    peak q_max (1: the screen's 0..1 scale); visit_gating None keeps the configuration's."""
    import agent_core as ac
    params = ac.controller_preset(controller).planner.charge
    params.q_max = float(q_max)
    if visit_gating is not None:
        params.visit_gating = bool(visit_gating)
    return params


def _planner_charges(p: np.ndarray, visits: np.ndarray | None, n: int, params) -> np.ndarray:
    import agent_core as ac
    from mas_protocol.bus import quantise
    p = np.asarray(p)
    shape = p.shape
    occ = quantise(p.reshape(1, -1) if p.ndim == 1 else p)          # the map bytes robots receive
    vis = None
    if visits is not None:
        v = np.asarray(visits).reshape(occ.shape)
        vis = np.minimum(v, 255).astype(np.uint8)                  # bus visit counts saturate at 255
    planner = ac.PotentialPlanner(ac.PlannerParams(charge=params))
    planner.set_map(occ, vis, coverage_count=int(n))
    return planner.charges().astype(np.float64).reshape(shape)


def cell_charge(p: np.ndarray, q_max: float = 1.0) -> np.ndarray:
    """Charge from occupancy alone (no visit gating), the planner's curve (default: Fig. 10 tent,
    q_max * 2 * min(p, 1 - p)) on the quantised map bytes."""
    return _planner_charges(p, None, 0, charge_params(q_max, visit_gating=False))


def gated_charge(p: np.ndarray, visits: np.ndarray, n: int, q_max: float = 1.0,
                 visit_gating: bool | None = None, controller: str = "default") -> np.ndarray:
    """The cell charge the planner uses (eq. 4-11 as the planner reads it: no charge once V > n,
    n = 0 included), for the named controller configuration's curve and gating."""
    return _planner_charges(p, visits, n, charge_params(q_max, visit_gating, controller))
