"""How true is a mission's map? The occupancy plane against the world's own geometry.

The completion criterion counts explored cells (p below coverage.free_below or above
coverage.occupied_above), whoever made them so: the footprint, a proximity hit, or the thesis's
object fill (Appendix B), which sets whole blobs of unknown-or-occupied cells to occupied. A cell
marked occupied far from every wall, box and cylinder is floor nobody saw; a cell marked free
inside an obstacle is a hole in a wall. Both are errors of the map, and the first also credits
the completion with cells that were never explored. Units: cm; the plane is [x cell, z cell]
like the server's grid.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import ndimage

from hil_stub.world import model as m
from hil_stub.world.reach import obstacle_mask


@dataclass
class MapAccuracy:
    cells: int                 # cells of the plane
    explored: int              # free or occupied by the coverage thresholds
    occupied: int              # p > occupied_above
    false_occupied: int        # occupied, farther than `margin_cm` from every obstacle and the arena edge
    false_free: int            # p < free_below with the cell centre inside an obstacle
    margin_cm: float

    @property
    def false_occupied_share(self) -> float:
        """Share of the explored cells that are floor marked occupied."""
        return self.false_occupied / self.explored if self.explored else 0.0

    def as_dict(self) -> dict:
        return {**asdict(self), "false_occupied_share": self.false_occupied_share}


def obstacle_distance(world: m.World, rows: int, cols: int, cell_cm: float) -> tuple[np.ndarray, np.ndarray]:
    """(inside, distance): per map cell [x, z], whether its centre lies inside an interior wall,
    box or cylinder, and its distance in cm to the nearest obstacle or the arena edge."""
    inside = obstacle_mask(world, cell_cm).T
    if inside.shape != (rows, cols):
        raise ValueError(f"map of {rows} x {cols} cells of {cell_cm:g} cm does not cover the world's "
                         f"{world.arena.width:g} x {world.arena.length:g} cm arena")
    padded = np.pad(inside, 1, constant_values=True)       # the arena edge is an obstacle too
    dist = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1] * cell_cm
    return inside, dist


def score(p: np.ndarray, world: m.World, cell_cm: float = 1.0, free_below: float = 0.4,
          occupied_above: float = 0.6, margin_cm: float = 3.0) -> MapAccuracy:
    """Errors of an occupancy plane p [x cell, z cell]. `margin_cm`: how far from an obstacle a
    proximity hit may honestly land (3 cm: the IR range estimate's spread near its threshold)."""
    p = np.asarray(p, dtype=float)
    if p.ndim != 2 or not np.all(np.isfinite(p)):
        raise ValueError("p must be a finite 2-D occupancy plane")
    if not margin_cm >= 0:
        raise ValueError("margin_cm must be >= 0")
    inside, dist = obstacle_distance(world, p.shape[0], p.shape[1], cell_cm)
    occ, free = p > occupied_above, p < free_below
    return MapAccuracy(cells=int(p.size), explored=int(occ.sum() + free.sum()), occupied=int(occ.sum()),
                       false_occupied=int((occ & (dist > margin_cm)).sum()),
                       false_free=int((free & inside).sum()), margin_cm=float(margin_cm))
