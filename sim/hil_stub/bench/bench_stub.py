"""Benchmark (prints figures, not a test): how fast the HIL stub's world runs, native world and
Python reference side by side, and how fast the batch simulator runs.

Every set-up uses the ideal link (the Python reference world models no radio).

1. Unpaced: the stub (python -m hil_stub, its own process) at a huge time scale, every robot's
   camera streaming (one client asks each robot for 40x40 RGB565 images back to back while it
   drives): simulated s per wall s and per CPU s of the stub, for 1, 3, 6, 12, 24 robots.
2. Paced: the default mission's set-up (6 robots, cameras streaming) at x10 on the mission
   clock: the world's largest lag behind the clock, sampled every 0.1 s.
3. Batch: 3-robot batch missions (thesis arena, cameras on), runs per wall minute and the
   simulated-time factor per CPU core.

    python sim/hil_stub/bench/bench_stub.py [--seconds 5] [--robots 1,3,6,12,24] [--impl native,python]
"""
from __future__ import annotations

import argparse
import os
import selectors
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
from hil_stub.control import send_command  # noqa: E402

IMG_REQ = b"\xb7\x00"
IMG_REPLY = 3 + 40 * 40 * 2


def image_clients(paths: list[str], stop: threading.Event, frames: list[int]) -> None:
    """One thread, every robot: set a speed, then ask for images back to back."""
    sel = selectors.DefaultSelector()
    fds = []
    for i, p in enumerate(paths):
        fd = os.open(p, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        fds.append(fd)
        sel.register(fd, selectors.EVENT_READ, i)
    time.sleep(0.3)
    for fd in fds:                       # drop the boot banner, then drive in an arc
        try:
            while os.read(fd, 65536):
                pass
        except BlockingIOError:
            pass
        os.write(fd, b"D,300,250\r")
    time.sleep(0.2)
    pending = [0] * len(fds)
    for i, fd in enumerate(fds):
        try:
            while os.read(fd, 65536):
                pass
        except BlockingIOError:
            pass
        os.write(fd, IMG_REQ)
    while not stop.is_set():
        for key, _ in sel.select(timeout=0.2):
            i = key.data
            try:
                data = os.read(key.fd, 65536)
            except (BlockingIOError, OSError):
                continue
            pending[i] += len(data)
            if pending[i] >= IMG_REPLY:
                pending[i] = 0
                frames[i] += 1
                os.write(key.fd, IMG_REQ)
    for fd in fds:
        os.close(fd)


def status(sock: Path) -> dict:
    """The stub's status; a busy machine may answer late, so a timed-out read is retried."""
    for _ in range(10):
        try:
            return send_command(sock, "status")
        except (TimeoutError, OSError):
            time.sleep(0.1)
    return send_command(sock, "status")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (Linux /proc), so figures survive a loaded machine."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_stub(n: int, seconds: float, scale: float, impl: str) -> dict:
    with tempfile.TemporaryDirectory() as run_dir:
        p = subprocess.Popen([sys.executable, "-m", "hil_stub", "--robots", str(n), "--vrpn-port", "0",
                              "--time-scale", str(scale), "--boot-window", "0.01", "--run-dir", run_dir,
                              "--world-impl", impl, "--link-profile", "ideal"],
                             stdout=subprocess.PIPE, text=True)
        try:
            paths = []
            for line in p.stdout:
                if line.startswith("robot "):
                    paths.append(line.split()[4])
                if line.strip() == "hil_stub ready":
                    break
            sock = Path(run_dir) / "control.sock"
            stop = threading.Event()
            frames = [0] * n
            th = threading.Thread(target=image_clients, args=(paths, stop, frames))
            th.start()
            time.sleep(1.0)
            f0, s0, w0 = sum(frames), status(sock)["sim_time"], time.monotonic()
            c0 = cpu_seconds(p.pid)
            lags = []
            while time.monotonic() - w0 < seconds:
                time.sleep(0.1)
                lags.append(status(sock)["lag"])
            lags.sort()
            f1, s1, w1 = sum(frames), status(sock)["sim_time"], time.monotonic()
            c1 = cpu_seconds(p.pid)
            stop.set()
            th.join(timeout=10)
            sim = s1 - s0
            return {"speed": sim / (w1 - w0), "per_cpu": sim / max(c1 - c0, 1e-3),
                    "fps": (f1 - f0) / max(sim, 1e-9) / n, "lag": lags[-1] if lags else 0.0,
                    "lag_p50": lags[len(lags) // 2] if lags else 0.0,
                    "load": os.getloadavg()[0]}
        finally:
            p.terminate()
            p.wait(timeout=10)


def batch_figures(runs: int) -> tuple[float, float]:
    """Runs per wall minute and simulated s per CPU s of 3-robot batch missions."""
    from batch_sim.mission import MissionSpec, run_mission
    from hil_stub.world.loader import default_world
    w0, c0, sim = time.monotonic(), time.process_time(), 0.0
    for seed in range(1, runs + 1):
        res = run_mission(MissionSpec(world=default_world(), robots=3, seed=seed, time_limit_s=600))
        sim += res.mission_time_s
    wall, cpu = time.monotonic() - w0, time.process_time() - c0
    return runs / wall * 60, sim / cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0, help="wall seconds measured per set-up")
    ap.add_argument("--robots", default="1,3,6,12,24")
    ap.add_argument("--impl", default="native,python", help="world implementations to compare")
    ap.add_argument("--paced-scale", type=float, default=10.0)
    ap.add_argument("--paced-robots", type=int, default=6)
    ap.add_argument("--batch-runs", type=int, default=3, help="0 skips the batch figures")
    a = ap.parse_args()
    impls = a.impl.split(",")
    print(f"link limit: {11520 / IMG_REPLY:.2f} frames/s per robot (40x40 RGB565 on 115200 8N1)")
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("unpaced, cameras streaming: sim s per wall s (per CPU s of the stub), frames per sim s per robot")
    print("robots  " + "  ".join(f"{i:>28s}" for i in impls))
    for n in (int(x) for x in a.robots.split(",")):
        cells = []
        for impl in impls:
            r = run_stub(n, a.seconds, 1e4, impl)
            cells.append(f"{r['speed']:7.2f} ({r['per_cpu']:7.2f}) {r['fps']:5.2f} f/s")
        print(f"{n:6d}  " + "  ".join(f"{c:>28s}" for c in cells), flush=True)
    for impl in impls:
        r = run_stub(a.paced_robots, a.seconds, a.paced_scale, impl)
        print(f"paced x{a.paced_scale:g}, {a.paced_robots} robots, cameras streaming, {impl}: "
              f"{r['speed']:.2f} sim s per wall s, world lag median {r['lag_p50'] * 1000:.0f} ms, "
              f"largest {r['lag'] * 1000:.0f} ms, {r['fps']:.2f} frames/s per robot "
              f"(load average {r['load']:.1f})", flush=True)
    if a.batch_runs:
        per_min, factor = batch_figures(a.batch_runs)
        print(f"batch, 3 robots, thesis arena, cameras on: {per_min:.1f} runs per wall minute, "
              f"{factor:.0f}x real time per CPU core")


if __name__ == "__main__":
    main()
