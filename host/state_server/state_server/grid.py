"""The occupancy grid: probability per cell, visit counts, and the arena-to-cell mapping
(protocol/frames.md: cell (i, j) covers x in [i*cell, (i+1)*cell), z in [j*cell, (j+1)*cell))."""
from __future__ import annotations

import math

import numpy as np
from mas_protocol import bus

from .config import ArenaConfig


class OccupancyGrid:
    """Invariants: p is float64 rows x cols with every value in [0, 1] (0 free, 0.5 unknown,
    1 occupied); visits is uint32 rows x cols, never decreasing."""

    def __init__(self, arena: ArenaConfig):
        self.arena = arena
        self.rows = arena.rows
        self.cols = arena.cols
        self.cell = float(arena.cell_cm)
        self.p = np.full((self.rows, self.cols), 0.5, dtype=np.float64)
        self.visits = np.zeros((self.rows, self.cols), dtype=np.uint32)

    @property
    def cells(self) -> int:
        return self.rows * self.cols

    def in_arena(self, x: float, z: float) -> bool:
        return (math.isfinite(x) and math.isfinite(z)
                and 0.0 <= x < self.rows * self.cell and 0.0 <= z < self.cols * self.cell)

    def cell_of(self, x: float, z: float) -> tuple[int, int] | None:
        """Cell containing arena point (x, z) cm, or None when outside the arena."""
        if not self.in_arena(x, z):
            return None
        i = min(int(math.floor(x / self.cell)), self.rows - 1)
        j = min(int(math.floor(z / self.cell)), self.cols - 1)
        return i, j

    def window(self, i: int, j: int, half: int) -> tuple[slice, slice]:
        """The (2*half+1)^2 square centred on cell (i, j), clipped to the grid (Appendix B's
        border cases)."""
        return (slice(max(i - half, 0), min(i + half + 1, self.rows)),
                slice(max(j - half, 0), min(j + half + 1, self.cols)))

    def copy(self) -> "OccupancyGrid":
        g = OccupancyGrid(self.arena)
        g.p[...] = self.p
        g.visits[...] = self.visits
        return g

    def load_arrays(self, p: np.ndarray, visits: np.ndarray) -> None:
        if p.shape != (self.rows, self.cols) or visits.shape != (self.rows, self.cols):
            raise ValueError(f"map arrays {p.shape}/{visits.shape} do not match the arena "
                             f"{self.rows} x {self.cols}")
        self.p[...] = p
        self.visits[...] = visits

    def quantised(self) -> np.ndarray:
        """Occupancy as on the bus: q = round(p * 254), uint8 0..254 (the codec's rounding)."""
        return bus.quantise(self.p)

    def visits_u8(self) -> np.ndarray:
        """Visit counts as on the bus: saturated at 255."""
        return np.minimum(self.visits, 255).astype(np.uint8)
