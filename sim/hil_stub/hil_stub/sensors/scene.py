"""The world's solids as numpy arrays, with vectorised 2-D ray casting for the IR sensors and
the camera. Every wall is an oriented box; cylinders and robots are circles. Units: cm."""
from __future__ import annotations

import math

import numpy as np

from ..world import model as m

KIND_BOX, KIND_CIRCLE = 0, 1


class Scene:
    """Static solids of a world. Invariant: arrays of boxes have equal length, likewise circles.
    Primitive index p < n_boxes is a box, then static circles, then the robots passed at query time."""

    def __init__(self, world: m.World):
        boxes = [self._wall_box(wl) for wl in world.all_walls()] + list(world.boxes)
        self.n_walls = len(world.all_walls())
        self.bx = np.array([b.centre[0] for b in boxes], float)
        self.bz = np.array([b.centre[1] for b in boxes], float)
        self.bc = np.array([math.cos(b.rotation) for b in boxes], float)
        self.bs = np.array([math.sin(b.rotation) for b in boxes], float)
        self.bhx = np.array([b.size[0] / 2 for b in boxes], float)
        self.bhz = np.array([b.size[1] / 2 for b in boxes], float)
        cyl = world.cylinders
        self.cx = np.array([c.centre[0] for c in cyl], float)
        self.cz = np.array([c.centre[1] for c in cyl], float)
        self.cr = np.array([c.diameter / 2 for c in cyl], float)
        self.height = np.array([b.height for b in boxes] + [c.height for c in cyl], float)
        self.colour = np.array([b.colour for b in boxes] + [c.colour for c in cyl], float).reshape(-1, 3)
        self.reflect = np.array([b.reflectivity for b in boxes] + [c.reflectivity for c in cyl], float)
        self.n_boxes = len(boxes)
        self.n_static = len(boxes) + len(cyl)

    @staticmethod
    def _wall_box(wl: m.Wall) -> m.Box:
        (ax, az), (bx, bz) = wl.a, wl.b
        length = math.hypot(bx - ax, bz - az)
        box = m.Box(((ax + bx) / 2, (az + bz) / 2), (length, wl.thickness), math.atan2(bz - az, bx - ax),
                    wl.height, wl.colour, wl.reflectivity)
        return box

    def clearance(self, x: float, z: float) -> float:
        """Distance (cm) from (x, z) to the nearest static solid's outline (0 inside one)."""
        px, pz = x - self.bx, z - self.bz
        eu = np.maximum(np.abs(self.bc * px + self.bs * pz) - self.bhx, 0.0)
        ev = np.maximum(np.abs(-self.bs * px + self.bc * pz) - self.bhz, 0.0)
        d = float(np.hypot(eu, ev).min()) if self.n_boxes else np.inf
        if len(self.cx):
            d = min(d, float((np.hypot(self.cx - x, self.cz - z) - self.cr).min()))
        return max(d, 0.0)

    def near(self, x: float, z: float, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """Indices of boxes and static circles whose outline may lie within `reach` cm of (x, z)."""
        px, pz = x - self.bx, z - self.bz
        eu = np.maximum(np.abs(self.bc * px + self.bs * pz) - self.bhx, 0.0)
        ev = np.maximum(np.abs(-self.bs * px + self.bc * pz) - self.bhz, 0.0)
        db = np.hypot(eu, ev)
        dc = np.hypot(self.cx - x, self.cz - z) - self.cr
        return np.nonzero(db < reach)[0], np.nonzero(dc < reach)[0]

    def cast(self, ox, oz, dx, dz, rx=None, rz=None, rr=None, bi=None, ci=None):
        """Distances along unit rays (origin ox, oz; direction dx, dz; 1-D arrays of N) to every
        primitive: returns (t [N, P], normal_dot [N, P]) with inf where a ray misses; a ray that
        starts inside a solid gets t = 0. Extra circles (rx, rz, rr) are appended (robots).
        normal_dot is |cos| of the incidence angle, used for shading and IR reflection.
        bi / ci restrict the boxes / static circles cast against (columns then follow that order)."""
        ox, oz, dx, dz = (np.asarray(a, float)[:, None] for a in (ox, oz, dx, dz))
        sel = slice(None) if bi is None else bi
        bx, bz, bc, bs, bhx, bhz = (a[sel] for a in (self.bx, self.bz, self.bc, self.bs, self.bhx, self.bhz))
        # Boxes: slab method in each box's own frame.
        px, pz = ox - bx, oz - bz
        u0 = bc * px + bs * pz
        v0 = -bs * px + bc * pz
        du = bc * dx + bs * dz
        dv = -bs * dx + bc * dz
        with np.errstate(divide="ignore", invalid="ignore"):
            iu = 1.0 / np.where(du == 0, 1e-30, du)
            iv = 1.0 / np.where(dv == 0, 1e-30, dv)
            t1u, t2u = (-bhx - u0) * iu, (bhx - u0) * iu
            t1v, t2v = (-bhz - v0) * iv, (bhz - v0) * iv
        tnu, tnv = np.minimum(t1u, t2u), np.minimum(t1v, t2v)
        tmin = np.maximum(tnu, tnv)
        tmax = np.minimum(np.maximum(t1u, t2u), np.maximum(t1v, t2v))
        hit = tmax >= np.maximum(tmin, 0.0)
        tb = np.where(hit, np.maximum(tmin, 0.0), np.inf)
        nb = np.where(tnu > tnv, np.abs(du), np.abs(dv))
        # Circles: static ones then extra (robots).
        csel = slice(None) if ci is None else ci
        cx, cz, cr = self.cx[csel], self.cz[csel], self.cr[csel]
        if rx is not None and len(rx):
            cx = np.concatenate([cx, np.asarray(rx, float)])
            cz = np.concatenate([cz, np.asarray(rz, float)])
            cr = np.concatenate([cr, np.asarray(rr, float)])
        if len(cx):
            qx, qz = ox - cx, oz - cz
            b = dx * qx + dz * qz
            c = qx * qx + qz * qz - cr * cr
            disc = b * b - c
            sq = np.sqrt(np.maximum(disc, 0.0))
            t_near = -b - sq
            tc = np.where(disc < 0, np.inf, np.where(t_near >= 0, t_near, np.where(-b + sq >= 0, 0.0, np.inf)))
            with np.errstate(invalid="ignore"):
                hx, hz = qx + tc * dx, qz + tc * dz
                nc = np.abs(hx * dx + hz * dz) / np.maximum(cr, 1e-9)
            nc = np.where(np.isfinite(tc), np.clip(nc, 0.0, 1.0), 0.0)
            return np.concatenate([tb, tc], axis=1), np.concatenate([nb, nc], axis=1)
        return tb, nb
