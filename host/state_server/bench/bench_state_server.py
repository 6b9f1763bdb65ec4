"""State-server benchmark (prints figures; not a test): engine step time with 20 robots,
observation-to-map latency over a real Zenoh session with 20 robots sending at 10 Hz, object
fill time on 120 x 240 and 1000 x 1000, and map payload bytes versus the thesis's 230,400 bytes
of doubles.

    python host/state_server/bench/bench_state_server.py [--seconds 20] [--port 0]
"""
from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()
ROOT = HERE.parents[3]
for p in (ROOT / "protocol" / "python", ROOT / "host" / "state_server"):
    sys.path.insert(0, str(p))

from mas_protocol import bus, zsession  # noqa: E402

from state_server import config  # noqa: E402
from state_server.engine import MapEngine  # noqa: E402
from state_server.fill import object_fill  # noqa: E402
from state_server.update import SENSOR_CAMERA, SENSOR_PROX  # noqa: E402


def pct(values, q):
    return float(np.percentile(np.asarray(values), q))


def explored_map(rows, cols, seed=1, boxes=8):
    """A plausible mid-run map: mostly free, unknown patches, sensed boxes."""
    rng = np.random.default_rng(seed)
    p = np.where(rng.random((rows, cols)) < 0.7, 0.2, 0.5)
    p = np.where(rng.random((rows, cols)) < 0.02, 0.9, p)
    for _ in range(boxes * max(1, rows * cols // 28800)):
        r, c = rng.integers(5, rows - 20), rng.integers(5, cols - 25)
        p[r:r + 11, c:c + 17] = 0.5
        p[r, c:c + 17] = 0.9
    return p


def bench_engine(robots=20, steps=600):
    cfg = config.Config().validate()
    e = MapEngine(cfg)
    rng = np.random.default_rng(0)
    pos = rng.uniform([5, 5], [115, 235], size=(robots, 2))
    times, fill_times = [], []
    for k in range(steps):
        pos = np.clip(pos + rng.normal(0, 1.0, pos.shape), [0, 0], [119.9, 239.9])
        for rid in range(robots):
            x, z = pos[rid]
            entries = [(SENSOR_PROX, min(x + 4, 119.9), z)] + \
                      ([(SENSOR_CAMERA, x, min(z + 20, 239.9))] if k % 25 == rid % 25 else [])
            e.queue_observation(rid + 1, entries)
        t0 = time.perf_counter()
        r = e.step(poses=[(rid + 1, float(x), float(z)) for rid, (x, z) in enumerate(pos)])
        dt = time.perf_counter() - t0
        (fill_times if r.fill is not None else times).append(dt)
    print(f"engine step, {robots} robots (footprint + 1-2 observations each), {steps} steps:")
    print(f"  without fill: median {pct(times, 50) * 1e3:.3f} ms, p99 {pct(times, 99) * 1e3:.3f} ms")
    print(f"  fill steps:   median {pct(fill_times, 50) * 1e3:.3f} ms, p99 {pct(fill_times, 99) * 1e3:.3f} ms")
    return e


def bench_fill():
    cfg = config.Config().validate()
    for rows, cols, reps in ((120, 240, 500), (1000, 1000, 30)):
        base = explored_map(rows, cols)
        ts = []
        for _ in range(reps):
            p = base.copy()
            t0 = time.perf_counter()
            r = object_fill(p, cfg.fill)
            ts.append(time.perf_counter() - t0)
        print(f"object fill {rows} x {cols}: median {pct(ts, 50) * 1e3:.3f} ms, p99 "
              f"{pct(ts, 99) * 1e3:.3f} ms ({r.blobs} candidate blobs, {r.filled} filled); "
              f"thesis: under 1 ms on 120 x 240")


def bench_payload(engine: MapEngine):
    thesis = 120 * 240 * 8
    g = engine.grid
    zero = np.zeros((120, 240), np.uint8)
    cases = {"initial map (all unknown)": (np.full((120, 240), 0.5), zero),
             "after the 20-robot engine run": (g.p, g.visits_u8()),
             "noisy mid-run map": (explored_map(120, 240), g.visits_u8())}
    print(f"map payload bytes (thesis: {thesis:,} bytes of doubles per map):")
    for name, (p, visits) in cases.items():
        occ = bus.quantise(p)
        for enc, vis in ((bus.ENCODING_RAW, None), (bus.ENCODING_ZLIB, None),
                         (bus.ENCODING_ZLIB, visits)):
            m = bus.MapMsg(1, 0.0, 120, 240, 1.0, 0.0, 0.0, 0, 0.0, 0, occ, vis, enc)
            n = len(m.encode())
            label = ("raw" if enc == 0 else "zlib") + (" + visits" if vis is not None else "")
            print(f"  {name:32s} {label:14s} {n:8,d} bytes ({thesis / n:6.1f}x smaller)")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bench_latency(seconds: float, robots=20):
    """20 robots send pose + observation + telemetry at 10 Hz; a probe hit on a fresh cell is
    timed from publication until a received map shows it."""
    import tempfile
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    run = Path(tempfile.mkdtemp(prefix="ss-bench-"))
    srv = subprocess.Popen([sys.executable, "-m", "state_server", "--listen", endpoint,
                            "--run-dir", str(run / "run"), "--report-every", "0"],
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    assert srv.stdout.readline().startswith("state_server ready")
    s = zsession.open_client(endpoint)
    pending: dict[tuple[int, int], float] = {}
    lat: list[float] = []
    lock = threading.Lock()

    def on_map(sample):
        m = bus.decode(sample.payload.to_bytes(), "map")
        now = time.perf_counter()
        with lock:
            for cell in [c for c in pending if m.occupancy[c] > 127]:
                lat.append(now - pending.pop(cell))

    sub = s.declare_subscriber("mas/map", on_map)
    rng = np.random.default_rng(2)
    pos = rng.uniform([10, 10], [110, 230], size=(robots, 2))
    seq = 0
    probe_cells = [(i, j) for i in range(2, 118, 4) for j in range(2, 238, 4)]
    rng.shuffle(probe_cells)
    t_end = time.perf_counter() + seconds
    tick = time.perf_counter()
    while time.perf_counter() < t_end:
        for rid in range(1, robots + 1):
            x, z = pos[rid - 1]
            s.put(bus.key_pose("mas", rid), bus.Pose(rid, seq, 0.0, time.time(), x, z, 0.0, True).encode())
            s.put(bus.key_obs("mas", rid), bus.Observation(rid, seq, time.time(), [
                bus.ObsEntry(SENSOR_PROX, 0, min(x + 4, 119.0), z)]).encode())
            s.put(bus.key_telemetry("mas", rid), bus.Telemetry(
                rid, seq, time.time(), 1.0 * seq, 1.0 * seq, 0, 0, 200, 200, 1, 1, 0, seq, 0, 0, 0, 0, 0).encode())
        if probe_cells and seq % 3 == 0:
            i, j = probe_cells.pop()
            with lock:
                pending[(i, j)] = time.perf_counter()
            # The probe is one more agent with its own sequence numbers.
            s.put(bus.key_obs("mas", robots + 1), bus.Observation(robots + 1, seq, time.time(), [
                bus.ObsEntry(SENSOR_PROX, 0, i + 0.5, j + 0.5)]).encode())
        seq += 1
        tick += 0.1
        time.sleep(max(0.0, tick - time.perf_counter()))
    time.sleep(0.5)
    sub.undeclare()
    s.close()
    srv.send_signal(signal.SIGTERM)
    srv.wait(timeout=60)
    print(f"observation-to-map latency over Zenoh, {robots} robots at 10 Hz (pose + obs + telemetry), "
          f"{len(lat)} probes:")
    if lat:
        print(f"  median {pct(lat, 50) * 1e3:.1f} ms, p99 {pct(lat, 99) * 1e3:.1f} ms "
              f"(bounded below by the 10 Hz step and 10 Hz map period)")
    print(f"  run folder: {run / 'run'}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--no-bus", action="store_true", help="skip the Zenoh latency run")
    a = ap.parse_args()
    e = bench_engine()
    bench_fill()
    bench_payload(e)
    if not a.no_bus:
        bench_latency(a.seconds)


if __name__ == "__main__":
    main()
