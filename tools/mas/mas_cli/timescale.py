"""The time scale of a simulated mission, chosen from measurements at start-up.

The full stack's CPU demand per mission second grows with the time scale: every component's
work (the HIL world, the agents' control loops and serial I/O, the bridge's poses, the state
server's map) is paced on the mission clock. `--time-scale auto` picks the highest scale this
machine can give with margin right now:

    scale = margin x available cores x speed / demand(N)

- available cores: the machine's cores less what other processes use, measured from
  /proc/stat while the calibration runs (a busy machine gets a lower scale);
- speed: how fast this machine runs the HIL's per-step work (native world: drive, collisions,
  IR, 40x40 camera frames) relative to the machine the demand model was measured on;
- demand(N): CPU seconds per mission second of the whole stack with N robots and cameras,
  measured there (`summary.json` records `cpu_per_mission_s` for every run, so the model can
  be re-measured: see DEMAND below).
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

# CPU s per mission s of the full stack (every component, cameras on, thesis arena), as
# base + per_robot x N: measured from `cpu_per_mission_s` in summary.json of
# `epuck-mas sim --robots N --time-scale 4` runs for N = 1, 3, 6 on the 2-core CI machine
# (0.19, 0.23, 0.29: the state server ~0.1, the HIL ~0.06, the bridge ~0.02, each agent ~0.015).
DEMAND_BASE = 0.16
DEMAND_PER_ROBOT = 0.022
# CPU s one round of the calibration workload took on that machine (see calibrate()).
REFERENCE_ROUND_CPU_S = 0.00050
MARGIN = 0.6            # use at most this share of the available CPU
SCALE_MIN, SCALE_MAX = 1.0, 20.0


@dataclass
class Choice:
    scale: float
    available_cores: float
    speed: float
    demand: float
    reason: str


def _cpu_busy() -> tuple[float, float]:
    """(busy, total) jiffies of the whole machine."""
    with open("/proc/stat", encoding="ascii") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    idle = v[3] + (v[4] if len(v) > 4 else 0)
    return float(sum(v) - idle), float(sum(v))


def calibrate(seconds: float = 0.3) -> tuple[float, float]:
    """Run the reference workload for about `seconds` of wall time: rounds of 10 physics steps
    of drive and collisions, 13 IR reads and one 40x40 camera frame for each of 6 robots on
    the thesis arena (fixed, whatever the mission, so the figure compares machines). Returns
    (CPU s per round, CPU cores that other processes kept busy meanwhile)."""
    from hil_stub import native
    from hil_stub.world.loader import default_world
    world = default_world()
    w = native.build(world)
    for i, r in enumerate(world.robots):
        w.add_robot(*r.start, 1.0, 1.0, 1.0, list(r.colour), native.link_rate(world), i)
    n = len(w)
    speeds = [(600.0 - 40 * i, 500.0 + 30 * i) for i in range(n)]
    w.render(0)                      # one-time set-up (the noise table) outside the timing
    b0, t0 = _cpu_busy()
    c0, wall0 = time.process_time(), time.monotonic()
    rounds = 0
    while time.monotonic() - wall0 < seconds:
        w.drive(speeds, 0.001, 10)
        for k in range(n):
            for _ in range(13):
                w.ir(k)
            w.render(k)
        rounds += 1
    cpu, wall = time.process_time() - c0, time.monotonic() - wall0
    b1, t1 = _cpu_busy()
    cores = os.cpu_count() or 1
    machine_busy = (b1 - b0) / max(t1 - t0, 1.0) * cores        # cores busy, all processes
    others = max(0.0, machine_busy - cpu / max(wall, 1e-6))
    return cpu / rounds, others


def choose(robots: int, camera: bool = True) -> Choice:
    """The scale for a mission of `robots` robots on this machine now."""
    cores = os.cpu_count() or 1
    cpu, others = calibrate()
    speed = REFERENCE_ROUND_CPU_S / max(cpu, 1e-9)
    available = max(0.25, cores - others)
    demand = DEMAND_BASE + DEMAND_PER_ROBOT * robots * (1.0 if camera else 0.7)
    raw = MARGIN * available * speed / demand
    scale = max(SCALE_MIN, min(SCALE_MAX, math.floor(raw * 2) / 2))
    reason = (f"{available:.1f} of {cores} cores free, this machine at {speed:.2f}x the reference, "
              f"{demand:.2f} CPU s per mission s for {robots} robots, {MARGIN:.0%} margin")
    return Choice(scale, available, speed, demand, reason)


def parse(value: str) -> float | None:
    """--time-scale: 'auto' (None) or a number > 0."""
    if value == "auto":
        return None
    try:
        v = float(value)
    except ValueError:
        raise ValueError(f"--time-scale: 'auto' or a number, not {value!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise ValueError("--time-scale must be > 0")
    return v
