"""Numpy implementation of the planner's cell sum and heading (thesis eq. 4-9, 4-10, 4-11 and
Appendix C), vectorised over the whole map in float64 as the thesis's MATLAB did. Used as the
baseline of the planner benchmark and as an independent check of the agent_core bindings.

Run: python host/agent_host/bench/planner_numpy.py [--quick]
Prints median and p99 microseconds per planner step for numpy and, when the agent_core module
is importable (build/python), for the C++ planner through the bindings, and their ratio.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np


def charges(occ: np.ndarray, visits: np.ndarray | None = None, coverage_count: int = 0,
            q_max: float = 0.25, curve: str = "tent", visit_gating: bool = True) -> np.ndarray:
    """Cell charge q_j from quantised occupancy (uint8, p = q/254; 255 invalid -> 0)."""
    p = occ.astype(np.float64) / 254.0
    if curve == "tent":
        q = q_max * 2.0 * np.minimum(p, 1.0 - p)
    elif curve == "quadratic":
        q = q_max * 4.0 * p * (1.0 - p)
    else:
        raise ValueError(f"unknown curve {curve!r}")
    q[occ == 255] = 0.0
    if visit_gating and visits is not None:
        q[visits > coverage_count] = 0.0
    return q


def cell_force(q: np.ndarray, x: float, z: float, cell_size: float = 1.0, origin_x: float = 0.0,
               origin_z: float = 0.0, agent_charge: float = 100.0, mu1: float = 1.0,
               exponent: float = 2.0, min_r2: float = 1.0, clamp: float = 2.0) -> tuple[float, float]:
    """Sum over cells of clamp(Q mu1 q r / max(|r|^2, min_r2)^((k+1)/2)), r to the cell centre."""
    rows, cols = q.shape
    rx = (origin_x + (np.arange(rows) + 0.5) * cell_size - x)[:, None]
    rz = (origin_z + (np.arange(cols) + 0.5) * cell_size - z)[None, :]
    r2 = np.maximum(rx * rx + rz * rz, min_r2)
    g = agent_charge * mu1 * q * r2 ** (-0.5 * (exponent + 1.0))
    fx, fz = g * rx, g * rz
    if clamp > 0:
        fx, fz = np.clip(fx, -clamp, clamp), np.clip(fz, -clamp, clamp)
    return float(fx.sum()), float(fz.sum())


def agent_force(x: float, z: float, peers, agent_charge: float = 100.0, mu2: float = 1.0,
                exponent: float = 2.0, min_r2: float = 1.0) -> tuple[float, float]:
    """Repulsion from peers given as (x, z, charge) tuples."""
    fx = fz = 0.0
    for px, pz, qj in peers:
        rx, rz = px - x, pz - z
        r2 = max(rx * rx + rz * rz, min_r2)
        f = mu2 * agent_charge * qj * r2 ** (-0.5 * (exponent + 1.0))
        fx -= f * rx
        fz -= f * rz
    return fx, fz


def plan(q: np.ndarray, x: float, z: float, peers=()) -> float:
    """Heading theta = atan2(F_z, F_x) with the default coefficients."""
    cx, cz = cell_force(q, x, z)
    ax, az = agent_force(x, z, peers)
    return math.atan2(cz + az, cx + ax)


def _stats(samples: list[float]) -> tuple[float, float]:
    s = sorted(samples)
    return s[len(s) // 2], s[min(len(s) - 1, len(s) * 99 // 100)]


def _bench(rows: int, cols: int, reps: int, rng: np.random.Generator) -> None:
    occ = np.where(rng.random((rows, cols)) < 0.3, 0, 127).astype(np.uint8)
    visits = rng.integers(0, 4, (rows, cols), dtype=np.uint8)
    poses = [(float(rng.uniform(0, rows)), float(rng.uniform(0, cols))) for _ in range(16)]
    peers = [(float(rng.uniform(0, rows)), float(rng.uniform(0, cols)), 100.0) for _ in range(5)]
    times = []
    for k in range(reps):
        t0 = time.perf_counter()
        q = charges(occ, visits, 1)
        plan(q, *poses[k % 16], peers)
        times.append((time.perf_counter() - t0) * 1e6)
    np_med, np_p99 = _stats(times)
    print(f"map {rows}x{cols}: numpy full step     median {np_med:10.1f} us  p99 {np_p99:10.1f} us")
    try:
        import agent_core as ac
    except ImportError:
        print("  (agent_core not importable: build it to get the ratio)")
        return
    pl = ac.PotentialPlanner()
    cpeers = [ac.Peer(i, ac.Pose2(px, pz, 0.0), qj) for i, (px, pz, qj) in enumerate(peers)]
    times = []
    for k in range(max(reps, 200)):
        t0 = time.perf_counter()
        pl.set_map(occ, visits, coverage_count=1)
        pl.plan(ac.Pose2(*poses[k % 16], 0.0), cpeers)
        times.append((time.perf_counter() - t0) * 1e6)
    c_med, c_p99 = _stats(times)
    print(f"  agent_core full step ({pl.active_kernel.name}) median {c_med:10.1f} us  p99 {c_p99:10.1f} us"
          f"  -> numpy / C++ = {np_med / c_med:6.1f}x")
    pl.set_map(occ, visits, coverage_count=1)
    times = []
    for k in range(max(reps, 200)):
        pose = ac.Pose2(*poses[k % 16], 0.0)
        t0 = time.perf_counter()
        pl.plan(pose, cpeers)
        times.append((time.perf_counter() - t0) * 1e6)
    c_med, c_p99 = _stats(times)
    print(f"  agent_core plan only (cached charges) median {c_med:8.1f} us  p99 {c_p99:10.1f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args()
    rng = np.random.default_rng(2011)
    _bench(120, 240, 50 if args.quick else 400, rng)
    _bench(1000, 1000, 3 if args.quick else 20, rng)


if __name__ == "__main__":
    main()
