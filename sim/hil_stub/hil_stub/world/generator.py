"""Seeded generator of random valid layouts, and placement of extra robots.

Same seed, same layout. Rejection sampling with clearance so robots can pass between objects.
"""
from __future__ import annotations

import copy
import math
import random

from . import model as m
from .geometry import layout_problems, start_problems

DARK = (25, 25, 25)
YELLOW = (230, 200, 30)


def random_world(seed: int, base: m.World | None = None, boxes: int = 6, cylinders: int = 3,
                 robots: int = 6, clearance: float = 9.0, tries: int = 20000) -> m.World:
    """A world like `base` (default models, thesis arena size) with randomly placed boxes
    (11 x 18 cm), cylinders (6.5 cm, dark or yellow) and robot start poses. Objects keep
    `clearance` cm between each other and from the walls (a 7 cm robot fits through)."""
    rng = random.Random(seed)
    w = copy.deepcopy(base) if base is not None else m.World()
    w.boxes, w.cylinders, w.robots = [], [], []
    W, L = w.arena.width, w.arena.length
    n = 0
    while len(w.boxes) < boxes:
        n += 1
        if n > tries:
            raise ValueError(f"cannot place {boxes} boxes with {clearance} cm clearance (seed {seed})")
        b = m.Box((rng.uniform(0, W), rng.uniform(0, L)), (11.0, 18.0), rng.uniform(0, math.pi))
        if any(not (clearance <= x <= W - clearance and clearance <= z <= L - clearance) for x, z in b.corners()):
            continue
        trial = copy.copy(w)
        trial.boxes = w.boxes + [b]
        if not layout_problems(trial, clearance):
            w.boxes.append(b)
    while len(w.cylinders) < cylinders:
        n += 1
        if n > 2 * tries:
            raise ValueError(f"cannot place {cylinders} cylinders (seed {seed})")
        r = 3.25 + clearance
        c = m.Cylinder((rng.uniform(r, W - r), rng.uniform(r, L - r)), 6.5,
                       colour=YELLOW if len(w.cylinders) % 3 == 1 else DARK)
        trial = copy.copy(w)
        trial.cylinders = w.cylinders + [c]
        if not layout_problems(trial, clearance):
            w.cylinders.append(c)
    add_robots(w, robots, rng)
    return w


def add_robots(w: m.World, count: int, rng: random.Random | None = None) -> None:
    """Extend w.robots to `count` robots (ids and names continue epuckN), at free random spots."""
    rng = rng or random.Random(len(w.robots))
    W, L = w.arena.width, w.arena.length
    tries = 0
    while len(w.robots) < count:
        tries += 1
        if tries > 50000:
            raise ValueError(f"no room for {count} robots")
        x, z = rng.uniform(6, W - 6), rng.uniform(6, L - 6)
        if start_problems(w, x, z, gap=3.0):
            continue
        rid = max([r.id for r in w.robots], default=0) + 1
        w.robots.append(m.Robot(rid, f"epuck{rid}", (x, z, rng.uniform(-math.pi, math.pi))))
