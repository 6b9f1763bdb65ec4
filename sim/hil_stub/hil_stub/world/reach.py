"""Is a layout fully reachable by the robots? A fine raster of the arena: the obstacles (walls,
boxes, cylinders, the arena edge) are dilated by the robot radius, the free space left is flood
filled from the robots' start poses, and every free floor cell must lie under the footprint of
some reachable pose. Units: cm."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from . import model as m


@dataclass
class Reach:
    """Outcome of `check`. Cell counts are on the raster (`res` cm square cells)."""
    res: float
    free_cells: int          # raster cells not inside an obstacle
    centre_cells: int        # cells a robot centre fits on (obstacles dilated by radius + margin)
    reachable_cells: int     # centre cells flood-filled from the starts
    unswept_cells: int       # free cells no reachable footprint covers
    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems


def obstacle_mask(w: m.World, res: float) -> np.ndarray:
    """Boolean raster [iz, ix] of cell centres inside an interior wall, box or cylinder."""
    nx, nz = int(math.ceil(w.arena.width / res)), int(math.ceil(w.arena.length / res))
    xs = (np.arange(nx) + 0.5) * res
    zs = (np.arange(nz) + 0.5) * res
    occ = np.zeros((nz, nx), dtype=bool)

    def window(x0, x1, z0, z1):
        ix0, ix1 = max(0, int((x0 / res) - 1)), min(nx, int(x1 / res) + 2)
        iz0, iz1 = max(0, int((z0 / res) - 1)), min(nz, int(z1 / res) + 2)
        gx, gz = np.meshgrid(xs[ix0:ix1], zs[iz0:iz1])
        return (slice(iz0, iz1), slice(ix0, ix1)), gx, gz

    for wl in w.walls:
        (ax, az), (bx, bz) = wl.a, wl.b
        h = wl.thickness / 2
        sl, gx, gz = window(min(ax, bx) - h, max(ax, bx) + h, min(az, bz) - h, max(az, bz) + h)
        vx, vz = bx - ax, bz - az
        l2 = vx * vx + vz * vz
        t = np.zeros_like(gx) if l2 == 0 else np.clip(((gx - ax) * vx + (gz - az) * vz) / l2, 0.0, 1.0)
        occ[sl] |= np.hypot(gx - ax - t * vx, gz - az - t * vz) <= h
    for b in w.boxes:
        r = b.bound_radius
        sl, gx, gz = window(b.centre[0] - r, b.centre[0] + r, b.centre[1] - r, b.centre[1] + r)
        c, s = math.cos(b.rotation), math.sin(b.rotation)
        dx, dz = gx - b.centre[0], gz - b.centre[1]
        ux, uz = c * dx + s * dz, -s * dx + c * dz
        occ[sl] |= (np.abs(ux) <= b.size[0] / 2) & (np.abs(uz) <= b.size[1] / 2)
    for cy in w.cylinders:
        r = cy.diameter / 2
        sl, gx, gz = window(cy.centre[0] - r, cy.centre[0] + r, cy.centre[1] - r, cy.centre[1] + r)
        occ[sl] |= np.hypot(gx - cy.centre[0], gz - cy.centre[1]) <= r
    return occ


def check(w: m.World, res: float = 0.5, margin: float = 0.5, sweep_radius: float = 6.0) -> Reach:
    """A robot of radius `w.physics.robot_radius` keeping `margin` cm of air must be able to
    drive from every start to every place its centre fits, and every free cell must lie within
    `sweep_radius` cm of a reachable centre (6 cm: inside the map's 13 x 13 cm footprint)."""
    occ = obstacle_mask(w, res)
    # The arena edge is an obstacle too: one ring of blocked cells around the raster.
    padded = np.pad(occ, 1, constant_values=True)
    dist = ndimage.distance_transform_edt(~padded) * res
    centres = (dist >= w.physics.robot_radius + margin)[1:-1, 1:-1]
    labels, _count = ndimage.label(centres)     # 4-connected
    problems: list[str] = []
    start_labels = set()
    for i, r in enumerate(w.robots):
        ix, iz = int(r.start[0] / res), int(r.start[1] / res)
        inside = 0 <= ix < occ.shape[1] and 0 <= iz < occ.shape[0]
        lab = labels[iz, ix] if inside else 0
        if lab == 0:
            problems.append(f"robots[{i}] starts where a robot does not fit")
        else:
            start_labels.add(int(lab))
    if not w.robots:
        problems.append("no robot start poses")
    reachable = np.isin(labels, list(start_labels)) if start_labels else np.zeros_like(centres)
    cut_off = int(centres.sum() - reachable.sum())
    if cut_off and start_labels:
        problems.append(f"{cut_off * res * res:.0f} cm^2 of room for a robot cannot be reached from the starts")
    if len(start_labels) > 1:
        problems.append("the robots start in separate regions")
    free = ~occ
    near = ndimage.distance_transform_edt(~reachable) * res <= sweep_radius if reachable.any() \
        else np.zeros_like(free)
    unswept = free & ~near
    if unswept.any() and start_labels:
        problems.append(f"{unswept.sum() * res * res:.0f} cm^2 of floor no robot footprint can cover")
    return Reach(res, int(free.sum()), int(centres.sum()), int(reachable.sum()), int(unswept.sum()), problems)
