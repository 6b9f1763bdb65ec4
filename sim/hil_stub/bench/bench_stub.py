"""Benchmark (prints figures, not a test): simulated seconds per wall second of the HIL stub for
1, 5 and 10 robots with every robot's camera in use, and the camera frames per second the link
sustains. The stub runs as its own process (python -m hil_stub) with a huge time scale so it
runs as fast as it can; one pyserial client thread per robot requests 40x40 RGB565 images
back to back while the robot drives.

    python sim/hil_stub/bench/bench_stub.py [--seconds 6] [--robots 1,5,10]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import serial

ROOT = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(ROOT / "sim/hil_stub"), str(ROOT / "protocol/python")]
from hil_stub.control import send_command  # noqa: E402

IMG_REPLY = 3 + 40 * 40 * 2


def client(path: str, stop: threading.Event, frames: list, idx: int) -> None:
    port = serial.Serial(path, 115200, timeout=5)
    time.sleep(0.3)
    port.reset_input_buffer()
    port.write(b"D,300,250\r")
    port.readline()
    while not stop.is_set():
        port.write(b"\xb7\x00")
        if len(port.read(IMG_REPLY)) == IMG_REPLY:
            frames[idx] += 1
    port.close()


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (Linux /proc), so figures survive a loaded machine."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(n: int, seconds: float, scale: float) -> tuple[float, float, float]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "sim/hil_stub"), str(ROOT / "protocol/python")]))
    with tempfile.TemporaryDirectory() as run_dir:
        p = subprocess.Popen([sys.executable, "-m", "hil_stub", "--robots", str(n), "--vrpn-port", "0",
                              "--time-scale", str(scale), "--boot-window", "0.01", "--run-dir", run_dir],
                             stdout=subprocess.PIPE, text=True, env=env)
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
            threads = [threading.Thread(target=client, args=(pth, stop, frames, i)) for i, pth in enumerate(paths)]
            for t in threads:
                t.start()
            time.sleep(0.5)
            f0, s0, w0 = sum(frames), send_command(sock, "status")["sim_time"], time.monotonic()
            c0 = cpu_seconds(p.pid)
            time.sleep(seconds)
            f1, s1, w1 = sum(frames), send_command(sock, "status")["sim_time"], time.monotonic()
            c1 = cpu_seconds(p.pid)
            stop.set()
            for t in threads:
                t.join(timeout=10)
            sim = s1 - s0
            return sim / (w1 - w0), sim / max(c1 - c0, 1e-3), (f1 - f0) / sim / n
        finally:
            p.terminate()
            p.wait(timeout=10)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--robots", default="1,5,10")
    a = ap.parse_args()
    print(f"ideal camera rate on a 115200 8N1 link: {11520 / IMG_REPLY:.2f} frames/s per robot (40x40 RGB565)")
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for n in (int(x) for x in a.robots.split(",")):
        speed, per_cpu, fps = run(n, a.seconds, scale=1000.0)
        print(f"{n:2d} robots, camera in use: {speed:6.2f} sim s per wall s ({per_cpu:6.2f} per CPU s "
              f"of the stub), {fps:.2f} frames per sim s per robot")
    speed, per_cpu, fps = run(1, a.seconds, scale=1.0)
    print(f" 1 robot paced at x1: {speed:.3f} sim s per wall s, {fps:.2f} frames/s sustained")


if __name__ == "__main__":
    main()
