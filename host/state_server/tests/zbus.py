"""Test helpers: a client Zenoh session that plays bridge and agents, an in-process server, and
a server subprocess reading its ready line."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from mas_protocol import bus, zsession

from state_server import config
from state_server.service import ServerOptions, StateServer

ROOT = Path(__file__).resolve().parents[3]


def wait_for(pred, timeout=5.0, period=0.02):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(period)
    return pred()


class Client:
    """Plays the tracking bridge and agent hosts on a client session."""

    def __init__(self, endpoint: str, prefix: str = "mas"):
        self.s = zsession.open_client(endpoint)
        self.prefix = prefix
        self.seq: dict[tuple[str, int], int] = {}

    def _next(self, kind, rid):
        k = (kind, rid)
        self.seq[k] = self.seq.get(k, -1) + 1
        return self.seq[k]

    def put(self, key: str, payload: bytes):
        self.s.put(key, payload)

    def pose(self, rid, x, z, heading=0.0, valid=True):
        m = bus.Pose(rid, self._next("P", rid), 0.0, time.time(), x, z, heading, valid)
        self.put(bus.key_pose(self.prefix, rid), m.encode())

    def obs(self, rid, *xz, sensor=bus.SENSOR_PROX, seq=None, epoch=None, stamp=None):
        seq = self._next("O", rid) if seq is None else seq
        m = bus.Observation(rid, seq, time.time() if stamp is None else stamp,
                            [bus.ObsEntry(sensor, 0, x, z) for x, z in xz],
                            bus.PROCESS_EPOCH if epoch is None else epoch)
        self.put(bus.key_obs(self.prefix, rid), m.encode())

    def telemetry(self, rid, left, right, prox=0, image=0):
        m = bus.Telemetry(rid, self._next("T", rid), time.time(), left, right, 0.0, 0.0, 200, 200,
                          bus.MODE_PLANNER, bus.LINK_UP, 0, 10, prox, image, 0, 0, (left + right) / 2)
        self.put(bus.key_telemetry(self.prefix, rid), m.encode())

    def get_map(self, planes=bus.PLANE_VISITS, timeout=3.0):
        for r in self.s.get(bus.key_map_current(self.prefix),
                            payload=bus.MapRequest(planes=planes).encode(), timeout=timeout):
            if r.ok is not None:
                return bus.decode(r.ok.payload.to_bytes(), "map")
        return None

    def get_event(self, timeout=3.0):
        for r in self.s.get(bus.key_event_last(self.prefix), timeout=timeout):
            if r.ok is not None:
                return bus.decode(r.ok.payload.to_bytes(), "event")
        return None

    def close(self):
        self.s.close()


class InProcessServer:
    def __init__(self, endpoint, run_dir, cfg=None, robots=None, **opts):
        # Reports are drawn only by the tests that check them (matplotlib costs seconds).
        self.cfg = cfg or config.from_dict({"records": {"report_final": False}})
        self.server = StateServer(self.cfg, ServerOptions(endpoint=endpoint, run_dir=Path(run_dir),
                                                          robots=robots, **opts))
        self.server.open()
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        self._stopped = False

    def stop(self):
        if not self._stopped:
            self._stopped = True
            self.server.stop("test")
            self.thread.join(timeout=10)
            self.server.close()


def env() -> dict[str, str]:
    e = dict(os.environ)
    paths = [str(ROOT / "protocol" / "python"), str(ROOT / "host" / "state_server")]
    e["PYTHONPATH"] = os.pathsep.join(paths + [e.get("PYTHONPATH", "")])
    return e


def spawn_server(endpoint: str, run_dir: Path, *args: str, extra_env=None) -> subprocess.Popen:
    """Start `python -m state_server` and wait for its ready line."""
    e = env()
    e.update(extra_env or {})
    run_dir.mkdir(parents=True, exist_ok=True)
    log = open(run_dir.parent / f"{run_dir.name}.stderr.log", "a")
    p = subprocess.Popen([sys.executable, "-m", "state_server", "--listen", endpoint,
                          "--run-dir", str(run_dir), *args], stdout=subprocess.PIPE,
                         stderr=log, text=True, env=e)
    log.close()
    line = p.stdout.readline()
    if not line.startswith("state_server ready"):
        p.kill()
        p.wait()
        raise RuntimeError(f"server did not start: {line!r}")
    return p
