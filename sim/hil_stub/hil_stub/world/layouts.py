"""Layout families for evaluation: seeded arenas with interior walls, corridors, dead ends, rooms
with doorways and clustered objects, in named difficulty classes. Every layout returned passes
the loader's checks and `reach.check` (fully reachable by the robots); a candidate that does not
is dropped and the next one drawn, so the same (class, seed) always gives the same layout.

Classes, roughly from easy to hard:
- open: scattered boxes and cylinders, like the thesis arena;
- clutter: clusters of boxes with narrow passages (9-14 cm of air for a 7 cm robot);
- rooms: a grid of rooms joined by doorways, some rooms dead ends;
- corridors: long walls forming a winding corridor with dead-end branches;
- maze: a maze on a coarse grid (many dead ends, a few loops).
Units: cm; angles in the model are radians, whole degrees when drawn.

    python -m hil_stub.world.layouts maze:3 --out worlds/   # maze-1.toml .. maze-3.toml
    python -m hil_stub.world.layouts open:1 clutter:1 rooms:1 corridors:1 maze:1 --png layouts.png
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass

from . import model as m
from .geometry import _grow as grow
from .geometry import _polys_overlap as polys_overlap
from .geometry import layout_problems, point_box_distance, point_segment_distance, start_problems
from .reach import check

CLASSES = ("open", "clutter", "rooms", "corridors", "maze")
DARK = (25, 25, 25)
YELLOW = (230, 200, 30)
WALL_T = 2.0          # interior wall thickness, cm
ROBOTS = 6            # start poses per layout (the batch adds more when it needs them)
ATTEMPTS = 400


class _NoRoom(ValueError):
    """A candidate without room for what its class needs (robots, enough boxes): drawn again."""


@dataclass
class Layout:
    cls: str
    seed: int
    attempt: int       # candidates drawn before this one passed (0: the first did)
    world: m.World

    @property
    def name(self) -> str:
        return f"{self.cls}-{self.seed}"


def _r(v: float) -> float:
    return round(v, 1)


def _wall(a, b) -> m.Wall:
    return m.Wall((_r(a[0]), _r(a[1])), (_r(b[0]), _r(b[1])), WALL_T)


def _clear_of_walls(w: m.World, x: float, z: float, r: float) -> bool:
    return all(point_segment_distance(x, z, wl.a, wl.b) >= r + wl.thickness / 2 for wl in w.walls)


def _free_spot(w: m.World, x: float, z: float, r: float, clearance: float) -> bool:
    """A disc of radius r at (x, z) keeps `clearance` from the arena edge, walls, boxes and
    cylinders."""
    W, L = w.arena.width, w.arena.length
    if not (r + clearance <= x <= W - r - clearance and r + clearance <= z <= L - r - clearance):
        return False
    if not _clear_of_walls(w, x, z, r + clearance):
        return False
    if any(point_box_distance(x, z, b) < r + clearance for b in w.boxes):
        return False
    return all(math.dist((x, z), c.centre) >= r + c.diameter / 2 + clearance for c in w.cylinders)


def _add_box(w: m.World, rng: random.Random, clearance: float, x: float, z: float,
             size=(11.0, 18.0), rotation_deg: int | None = None) -> bool:
    deg = rng.randrange(0, 180) if rotation_deg is None else rotation_deg
    b = m.Box((_r(x), _r(z)), size, math.radians(deg))
    if any(not (clearance <= px <= w.arena.width - clearance and clearance <= pz <= w.arena.length - clearance)
           for px, pz in b.corners()):
        return False
    # Walls: points every 2 cm along the edges keep the clearance (a wall through the box
    # passes within 1 cm of one of them).
    if not all(_clear_of_walls(w, px, pz, clearance) for px, pz in _edge_points(b)):
        return False
    # The checks of layout_problems(world + b, clearance) that involve b (the rest already hold).
    gb = grow(b, clearance / 2)
    for o in w.boxes:
        go = grow(o, clearance / 2)
        if math.dist(b.centre, o.centre) < gb.bound_radius + go.bound_radius and \
                polys_overlap(gb.corners(), go.corners()):
            return False
    if any(point_box_distance(*c.centre, b) < c.diameter / 2 + clearance for c in w.cylinders):
        return False
    w.boxes.append(b)
    return True


def _edge_points(b: m.Box, step: float = 2.0) -> list[tuple[float, float]]:
    cs = b.corners()
    out = []
    for i in range(4):
        (x1, z1), (x2, z2) = cs[i], cs[(i + 1) % 4]
        n = max(1, int(math.dist((x1, z1), (x2, z2)) / step))
        out += [(x1 + (x2 - x1) * k / n, z1 + (z2 - z1) * k / n) for k in range(n)]
    return out


def _scatter_boxes(w, rng, count, clearance=9.0, tries=3000, region=None) -> None:
    x0, z0, x1, z1 = region or (0.0, 0.0, w.arena.width, w.arena.length)
    n = placed = 0
    while placed < count and n < tries:
        n += 1
        placed += _add_box(w, rng, clearance, rng.uniform(x0, x1), rng.uniform(z0, z1))


def _scatter_cylinders(w, rng, count, clearance=9.0, tries=3000) -> None:
    n = 0
    while count and n < tries:
        n += 1
        x, z = rng.uniform(0, w.arena.width), rng.uniform(0, w.arena.length)
        if _free_spot(w, x, z, 3.25, clearance):
            w.cylinders.append(m.Cylinder((_r(x), _r(z)), 6.5, colour=YELLOW if len(w.cylinders) % 3 == 1 else DARK))
            count -= 1


def _place_robots(w: m.World, rng: random.Random, count: int = ROBOTS) -> None:
    """Start poses in the near third of the arena when they fit there, else anywhere."""
    W, L = w.arena.width, w.arena.length
    tries = 0
    while len(w.robots) < count:
        tries += 1
        if tries > 20000:
            raise _NoRoom("no room for the robots")
        zmax = L / 3 if tries < 5000 else L
        x, z = _r(rng.uniform(6, W - 6)), _r(rng.uniform(6, min(zmax, L - 6)))
        if start_problems(w, x, z, gap=3.0):
            continue
        rid = len(w.robots) + 1
        w.robots.append(m.Robot(rid, f"epuck{rid}", (x, z, math.radians(rng.randrange(-180, 180)))))


def _open(w, rng):
    _scatter_boxes(w, rng, rng.randint(5, 8))
    _scatter_cylinders(w, rng, 3)


def _clutter(w, rng):
    sizes = [(11.0, 18.0), (11.0, 18.0), (22.0, 18.0), (11.0, 36.0)]
    for _ in range(rng.randint(3, 4)):
        cx, cz = rng.uniform(25, w.arena.width - 25), rng.uniform(30, w.arena.length - 30)
        want, n, placed = rng.randint(4, 6), 0, 0
        while placed < want and n < 600:
            n += 1
            a, d = rng.uniform(0, 2 * math.pi), rng.uniform(0, 24 + 6 * placed)
            placed += _add_box(w, rng, rng.uniform(9.0, 12.0), cx + d * math.cos(a), cz + d * math.sin(a),
                               rng.choice(sizes), rng.choice((0, 90, rng.randrange(0, 180))))
    if len(w.boxes) < 9:
        raise _NoRoom("clusters too sparse")
    _scatter_cylinders(w, rng, 3)


def _door_wall(w, rng, a, b, door=None) -> None:
    """A wall a -> b with one doorway (16-26 cm) somewhere along it, at least 4 cm from its ends."""
    length = math.dist(a, b)
    width = door if door is not None else rng.uniform(16.0, 26.0)
    if length < width + 8:
        return
    s = rng.uniform(4.0, length - width - 4.0)
    ux, uz = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    p = (a[0] + ux * s, a[1] + uz * s)
    q = (a[0] + ux * (s + width), a[1] + uz * (s + width))
    w.walls.append(_wall(a, p))
    w.walls.append(_wall(q, b))


def _rooms(w, rng):
    W, L = w.arena.width, w.arena.length
    rows = rng.choice((3, 4))
    xs = [0.0, rng.uniform(0.4, 0.6) * W, W]
    zs = [0.0] + [L * k / rows + rng.uniform(-8, 8) for k in range(1, rows)] + [L]
    for j in range(1, rows):                       # walls across the arena, one per column
        for i in range(2):
            if rng.random() < 0.85:
                _door_wall(w, rng, (xs[i], zs[j]), (xs[i + 1], zs[j]))
    for j in range(rows):                          # the wall between the two columns
        if rng.random() < 0.75:
            _door_wall(w, rng, (xs[1], zs[j]), (xs[1], zs[j + 1]))
    for i in range(2):
        for j in range(rows):
            if rng.random() < 0.6:
                _scatter_boxes(w, rng, 1, tries=60, region=(xs[i], zs[j], xs[i + 1], zs[j + 1]))
    _scatter_cylinders(w, rng, 3)


def _corridors(w, rng):
    W, L = w.arena.width, w.arena.length
    along = rng.random() < 0.4            # long walls along the arena's length
    span, depth = (L, W) if along else (W, L)
    pos = rng.uniform(22, 34)
    levels = []
    while pos < depth - 20:
        levels.append(pos)
        pos += rng.uniform(22, 34)

    def seg(u0, u1, v):                   # u along the wall, v across
        return ((v, u0), (v, u1)) if along else ((u0, v), (u1, v))

    for v in levels:
        gap = rng.uniform(18, 26)
        kind = rng.random()
        if kind < 0.4:                    # gap at the start
            w.walls.append(_wall(*seg(gap, span, v)))
        elif kind < 0.8:                  # gap at the end
            w.walls.append(_wall(*seg(0, span - gap, v)))
        else:                             # gap in the middle: two dead-end branches beyond
            c = rng.uniform(0.3, 0.7) * span
            w.walls.append(_wall(*seg(0, c - gap / 2, v)))
            w.walls.append(_wall(*seg(c + gap / 2, span, v)))
    _scatter_boxes(w, rng, rng.randint(0, 3), tries=300)
    _scatter_cylinders(w, rng, 3)


def _maze(w, rng):
    W, L = w.arena.width, w.arena.length
    cols, rows = rng.choice(((4, 6), (4, 7), (4, 8)))
    cw, ch = W / cols, L / rows
    # Randomised depth-first search: a spanning tree of the cells; every other edge is a wall.
    seen, stack, open_edges = {(0, 0)}, [(0, 0)], set()
    while stack:
        c = stack[-1]
        nbrs = [(c[0] + dx, c[1] + dz) for dx, dz in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= c[0] + dx < cols and 0 <= c[1] + dz < rows and (c[0] + dx, c[1] + dz) not in seen]
        if not nbrs:
            stack.pop()
            continue
        n = rng.choice(nbrs)
        open_edges.add(frozenset((c, n)))
        seen.add(n)
        stack.append(n)
    for i in range(cols):
        for j in range(rows):
            for n, a, b in (((i + 1, j), ((i + 1) * cw, j * ch), ((i + 1) * cw, (j + 1) * ch)),
                              ((i, j + 1), (i * cw, (j + 1) * ch), ((i + 1) * cw, (j + 1) * ch))):
                if n[0] >= cols or n[1] >= rows or frozenset(((i, j), n)) in open_edges:
                    continue
                if rng.random() < 0.08:   # a few loops
                    continue
                w.walls.append(_wall(a, b))
    _scatter_cylinders(w, rng, 3)


_MAKERS = {"open": _open, "clutter": _clutter, "rooms": _rooms, "corridors": _corridors, "maze": _maze}


def generate(cls: str, seed: int, base: m.World | None = None) -> Layout:
    """The layout `seed` of class `cls`: deterministic, valid and fully reachable. `base` gives
    the arena size and the sensor/physics models (default: the model defaults, 120 x 240 cm)."""
    if cls not in _MAKERS:
        raise ValueError(f"unknown layout class '{cls}' (one of {', '.join(CLASSES)})")
    for attempt in range(ATTEMPTS):
        rng = random.Random(f"{cls}/{seed}/{attempt}")
        w = m.World(arena=base.arena, ir=base.ir, camera=base.camera, odometry=base.odometry,
                    physics=base.physics) if base is not None else m.World()
        try:
            _MAKERS[cls](w, rng)
            _place_robots(w, rng)
        except _NoRoom:
            continue
        if not layout_problems(w) and check(w).ok:
            return Layout(cls, seed, attempt, w)
    raise ValueError(f"no valid {cls} layout for seed {seed} in {ATTEMPTS} candidates")


def parse_spec(text: str) -> list[tuple[str, list[int]]]:
    """'maze:20' -> [('maze', [1..20])]; 'maze:20,rooms:5'; 'rooms:3-7' (seeds 3..7)."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        cls, sep, k = part.partition(":")
        if cls not in _MAKERS:
            raise ValueError(f"--layouts {part}: unknown class '{cls}' (one of {', '.join(CLASSES)})")
        try:
            if not sep:
                raise ValueError
            lo, dash, hi = k.partition("-")
            seeds = list(range(int(lo), int(hi) + 1)) if dash else list(range(1, int(k) + 1))
        except ValueError:
            raise ValueError(f"--layouts {part}: expected CLASS:K or CLASS:FIRST-LAST") from None
        if not seeds:
            raise ValueError(f"--layouts {part}: no layouts")
        out.append((cls, seeds))
    if not out:
        raise ValueError(f"--layouts '{text}': nothing given")
    return out


def world_table(w: m.World) -> dict:
    """The layout part of a world (arena, walls, boxes, cylinders, robots) as a world-file table
    for the loader (angles in degrees); the sensor and physics models are left at their defaults."""
    a = w.arena
    return {
        "arena": {"width": a.width, "length": a.length, "wall_height": a.wall_height, "checker": a.checker},
        "walls": [{"a": list(wl.a), "b": list(wl.b), "thickness": wl.thickness, "height": wl.height}
                  for wl in w.walls],
        "boxes": [{"centre": list(b.centre), "size": list(b.size), "rotation": round(math.degrees(b.rotation), 6)}
                  for b in w.boxes],
        "cylinders": [{"centre": list(c.centre), "diameter": c.diameter, "colour": list(c.colour)}
                      for c in w.cylinders],
        "robots": [{"id": r.id, "name": r.name,
                    "start": [r.start[0], r.start[1], round(math.degrees(r.start[2]), 6)]} for r in w.robots],
    }


def to_toml(layout: Layout) -> str:
    import tomli_w
    head = (f"# Generated layout: class {layout.cls}, seed {layout.seed} "
            f"(hil_stub.world.layouts.generate('{layout.cls}', {layout.seed})). Units: cm, degrees.\n\n")
    return head + tomli_w.dumps(world_table(layout.world))


def draw(items: list[Layout], path: str) -> None:
    """One panel per layout, seen from above (walls black, boxes tan, targets dark, starts green)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    fig, axes = plt.subplots(1, len(items), figsize=(1.6 * len(items), 3.6), squeeze=False)
    for ax, lay in zip(axes[0], items):
        w = lay.world
        ax.set_xlim(0, w.arena.width)
        ax.set_ylim(0, w.arena.length)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(lay.name, fontsize=8)
        for wl in w.walls:
            ax.plot([wl.a[0], wl.b[0]], [wl.a[1], wl.b[1]], "k-", lw=1.5)
        for b in w.boxes:
            ax.add_patch(Polygon(b.corners(), color="tan"))
        for c in w.cylinders:
            ax.add_patch(Circle(c.centre, c.diameter / 2, color=[v / 255 for v in c.colour]))
        for r in w.robots:
            ax.add_patch(Circle(r.start[:2], 3.5, color="green"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(prog="python -m hil_stub.world.layouts",
                                 description="Write generated layouts as world files, or draw them.")
    ap.add_argument("layouts", nargs="+", metavar="CLASS:K", help="e.g. maze:3 or rooms:2-4")
    ap.add_argument("--out", help="folder for the world files (<class>-<seed>.toml)")
    ap.add_argument("--png", help="draw the layouts side by side into this image")
    a = ap.parse_args(argv)
    try:
        items = [generate(cls, s) for spec in a.layouts for cls, seeds in parse_spec(spec) for s in seeds]
    except ValueError as e:
        print(f"layouts: {e}", file=__import__("sys").stderr)
        return 2
    if a.out:
        import os
        os.makedirs(a.out, exist_ok=True)
        for lay in items:
            with open(os.path.join(a.out, f"{lay.name}.toml"), "w", encoding="utf-8") as f:
                f.write(to_toml(lay))
            print(os.path.join(a.out, f"{lay.name}.toml"))
    if a.png:
        draw(items, a.png)
        print(a.png)
    if not a.out and not a.png:
        for lay in items:
            print(to_toml(lay))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
