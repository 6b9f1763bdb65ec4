"""Collision resolution: robots (discs of radius 3.5 cm) against walls, boxes, cylinders and each
other. Positional projection: after resolve() no disc overlaps a solid by more than `TOL` cm."""
from __future__ import annotations

import math

from ..sensors.scene import Scene
from .drive import Body

TOL = 1e-6
BROAD_MARGIN = 6.0   # cm: static solids nearer than this are checked every step


class Collider:
    def __init__(self, scene: Scene, radius: float):
        self.s = scene
        self.r = radius
        self._near: dict[int, tuple[float, float, list[int], list[int]]] = {}
        self._free: dict[int, tuple[float, float, float]] = {}   # x, z, radius of solid-free disc

    def _candidates(self, i: int, b: Body):
        """Broad phase, refreshed when the body has moved more than 2 cm."""
        cached = self._near.get(i)
        if cached and math.hypot(b.x - cached[0], b.z - cached[1]) < 2.0:
            return cached[2], cached[3]
        s = self.s
        boxes = [k for k in range(s.n_boxes)
                 if math.hypot(b.x - s.bx[k], b.z - s.bz[k]) < self.r + math.hypot(s.bhx[k], s.bhz[k]) + BROAD_MARGIN]
        circ = [k for k in range(len(s.cx))
                if math.hypot(b.x - s.cx[k], b.z - s.cz[k]) < self.r + s.cr[k] + BROAD_MARGIN]
        self._near[i] = (b.x, b.z, boxes, circ)
        return boxes, circ

    def _surely_clear(self, i: int, b: Body) -> bool:
        """True when the body is inside a disc known to be free of static solids (the common
        open-floor case), so the narrow phase can be skipped."""
        f = self._free.get(i)
        if f and math.hypot(b.x - f[0], b.z - f[1]) < f[2]:
            return True
        slack = self.s.clearance(b.x, b.z) - self.r - TOL
        if slack > 0.5:
            self._free[i] = (b.x, b.z, slack)
            return True
        self._free.pop(i, None)
        return False

    def _push_static(self, i: int, b: Body) -> bool:
        if self._surely_clear(i, b):
            return False
        s, r = self.s, self.r
        moved = False
        boxes, circ = self._candidates(i, b)
        for k in boxes:
            c, sn = s.bc[k], s.bs[k]
            px, pz = b.x - s.bx[k], b.z - s.bz[k]
            u, v = c * px + sn * pz, -sn * px + c * pz
            hx, hz = s.bhx[k], s.bhz[k]
            cu, cv = max(-hx, min(hx, u)), max(-hz, min(hz, v))
            du, dv = u - cu, v - cv
            d = math.hypot(du, dv)
            if d >= r - TOL:
                continue
            if d > 1e-12:
                nu, nv, depth = du / d, dv / d, r - d
            else:   # centre inside the box: leave through the nearest face
                ex, ez = hx - abs(u), hz - abs(v)
                if ex < ez:
                    nu, nv, depth = math.copysign(1.0, u), 0.0, ex + r
                else:
                    nu, nv, depth = 0.0, math.copysign(1.0, v), ez + r
            b.x += (c * nu - sn * nv) * depth
            b.z += (sn * nu + c * nv) * depth
            moved = True
        for k in circ:
            dx, dz = b.x - s.cx[k], b.z - s.cz[k]
            d = math.hypot(dx, dz)
            need = r + s.cr[k]
            if d >= need - TOL:
                continue
            if d < 1e-12:
                dx, dz, d = 1.0, 0.0, 1.0
            b.x += dx / d * (need - d)
            b.z += dz / d * (need - d)
            moved = True
        return moved

    def resolve(self, bodies: list[Body], passes: int = 4) -> int:
        """Project every body out of the solids and out of each other. Returns contacts found."""
        contacts = 0
        r2 = 2 * self.r
        for _ in range(passes):
            any_moved = False
            for i, b in enumerate(bodies):
                if self._push_static(i, b):
                    contacts += 1
                    any_moved = True
            for i in range(len(bodies)):
                a = bodies[i]
                for j in range(i + 1, len(bodies)):
                    o = bodies[j]
                    dx, dz = o.x - a.x, o.z - a.z
                    if abs(dx) >= r2 or abs(dz) >= r2:
                        continue
                    d = math.hypot(dx, dz)
                    if d >= r2 - TOL:
                        continue
                    if d < 1e-12:
                        dx, dz, d = 1.0, 0.0, 1.0
                    half = (r2 - d) / 2 + TOL
                    a.x -= dx / d * half
                    a.z -= dz / d * half
                    o.x += dx / d * half
                    o.z += dz / d * half
                    contacts += 1
                    any_moved = True
            if not any_moved:
                break
        return contacts
