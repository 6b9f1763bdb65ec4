"""Layout checks shared by the loader and the generator: objects inside the arena, no overlaps,
clearance around robot start poses. Distances in cm."""
from __future__ import annotations

import math

from . import model as m

ROBOT_RADIUS = 3.5


def point_box_distance(px: float, pz: float, b: m.Box) -> float:
    """Distance from a point to a box (0 inside)."""
    c, s = math.cos(b.rotation), math.sin(b.rotation)
    dx, dz = px - b.centre[0], pz - b.centre[1]
    ux, uz = c * dx + s * dz, -s * dx + c * dz
    ex = max(abs(ux) - b.size[0] / 2, 0.0)
    ez = max(abs(uz) - b.size[1] / 2, 0.0)
    return math.hypot(ex, ez)


def point_segment_distance(px, pz, a, b) -> float:
    ax, az = a
    bx, bz = b
    vx, vz = bx - ax, bz - az
    L2 = vx * vx + vz * vz
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * vx + (pz - az) * vz) / L2))
    return math.hypot(px - ax - t * vx, pz - az - t * vz)


def _polys_overlap(p, q) -> bool:
    """Separating-axis test for two convex polygons (lists of (x, z))."""
    for poly in (p, q):
        for i in range(len(poly)):
            x1, z1 = poly[i]
            x2, z2 = poly[(i + 1) % len(poly)]
            nx, nz = z1 - z2, x2 - x1
            pa = [nx * x + nz * z for x, z in p]
            qa = [nx * x + nz * z for x, z in q]
            if max(pa) < min(qa) or max(qa) < min(pa):
                return False
    return True


def _grow(b: m.Box, margin: float) -> m.Box:
    return m.Box(b.centre, (b.size[0] + 2 * margin, b.size[1] + 2 * margin), b.rotation)


def layout_problems(w: m.World, clearance: float = 0.0) -> list[str]:
    """Human-readable problems with a layout; empty when valid. `clearance` (cm) is extra
    free space demanded between objects (the generator uses it, files need none)."""
    out: list[str] = []
    W, L = w.arena.width, w.arena.length
    for i, b in enumerate(w.boxes):
        if any(not (0 <= x <= W and 0 <= z <= L) for x, z in b.corners()):
            out.append(f"boxes[{i}] extends outside the arena")
    for i, c in enumerate(w.cylinders):
        r = c.diameter / 2
        if not (r <= c.centre[0] <= W - r and r <= c.centre[1] <= L - r):
            out.append(f"cylinders[{i}] extends outside the arena")
    for i, b in enumerate(w.boxes):
        for j in range(i + 1, len(w.boxes)):
            if _polys_overlap(_grow(b, clearance / 2).corners(), _grow(w.boxes[j], clearance / 2).corners()):
                out.append(f"boxes[{i}] overlaps boxes[{j}]")
        for j, c in enumerate(w.cylinders):
            if point_box_distance(*c.centre, b) < c.diameter / 2 + clearance:
                out.append(f"cylinders[{j}] overlaps boxes[{i}]")
    for i, c in enumerate(w.cylinders):
        for j in range(i + 1, len(w.cylinders)):
            d = math.dist(c.centre, w.cylinders[j].centre)
            if d < (c.diameter + w.cylinders[j].diameter) / 2 + clearance:
                out.append(f"cylinders[{i}] overlaps cylinders[{j}]")
    for i, r in enumerate(w.robots):
        x, z = r.start[0], r.start[1]
        out += [f"robots[{i}] {p}" for p in start_problems(w, x, z, skip=i)]
    return out


def start_problems(w: m.World, x: float, z: float, skip: int = -1, gap: float = 0.5) -> list[str]:
    """Why a 7 cm robot cannot start at (x, z); `gap` cm of air is demanded around it."""
    R = ROBOT_RADIUS + gap
    out = []
    if not (R <= x <= w.arena.width - R and R <= z <= w.arena.length - R):
        out.append("starts against or outside the arena walls")
    for j, b in enumerate(w.boxes):
        if point_box_distance(x, z, b) < R:
            out.append(f"starts inside or against boxes[{j}]")
    for j, c in enumerate(w.cylinders):
        if math.hypot(x - c.centre[0], z - c.centre[1]) < R + c.diameter / 2:
            out.append(f"starts inside or against cylinders[{j}]")
    for j, wall in enumerate(w.walls):
        if point_segment_distance(x, z, wall.a, wall.b) < R + wall.thickness / 2:
            out.append(f"starts against walls[{j}]")
    for j, o in enumerate(w.robots):
        if j != skip and j < len(w.robots) and math.hypot(x - o.start[0], z - o.start[1]) < 2 * ROBOT_RADIUS + gap:
            out.append(f"overlaps robots[{j}]")
    return out
