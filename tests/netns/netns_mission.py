"""A mission spread over network namespaces as over machines (docs/multi-machine.md): the state
server, the HIL stub and the tracking bridge on host `srv`, each robot's agent host on its own
host `r<id>`, all talking Zenoh over the bridge of netns_net.Net. The robots' serial links stay
local to each agent host, as a Bluetooth link is (the HIL's ptys are files). Observations are
the HIL's own: sim time, robot positions and the wheel speeds the firmware runs."""
from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import time

from hil_stub.control import send_command
from hil_stub.world.loader import load_world
from mas_cli.supervisor import Component, Supervisor

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SMALL_WORLD = os.path.join(REPO, "tests", "e2e", "small_world.toml")
WALL_DEADLINE = 120.0     # wall s a start-up condition may take on a loaded machine

_PTY = re.compile(r"^robot (\d+) (\S+) (\S+) (\S+)$")
_VRPN = re.compile(r"^vrpn ([\d.]+):(\d+)$")


def agent_binary() -> str:
    build = os.environ.get("MAS_BUILD", os.path.join(REPO, "build"))
    return os.path.join(build, "host", "agent_host", "app", "agent_host")


class SpreadMission:
    def __init__(self, net, run_dir, robots=(1, 2), skew: dict[int, float] | None = None):
        self.net, self.run_dir, self.robots = net, str(run_dir), list(robots)
        self.skew = skew or {}
        self.sup = Supervisor()
        self.agents: dict[int, Component] = {}
        self.control: str | None = None

    def _log(self, name: str) -> str:
        return os.path.join(self.run_dir, "logs", f"{name}.log")

    def _start(self, host: str, name: str, argv: list[str], env: dict, ready: str) -> Component:
        comp = Component(name, self.net.wrap(host, argv), self._log(name), env, ready=ready)
        self.sup.start(comp, ready_timeout=WALL_DEADLINE)
        return comp

    def start(self) -> "SpreadMission":
        srv = self.net.add_host("srv")
        for rid in self.robots:
            self.net.add_host(f"r{rid}")
        ep = f"tcp/{srv}:7447"
        env = {"MAS_TIME_SCALE": "1", "MAS_TIME_ORIGIN": repr(time.time())}
        arena = load_world(SMALL_WORLD).arena
        os.makedirs(self.run_dir, exist_ok=True)
        cfg = os.path.join(self.run_dir, "state_server.toml")
        with open(cfg, "w", encoding="utf-8") as f:
            f.write(f"[arena]\nwidth_cm = {arena.width!r}\nlength_cm = {arena.length!r}\n")
        py = [sys.executable, "-u", "-m"]
        ids = ",".join(map(str, self.robots))
        self._start("srv", "state_server", py + [
            "state_server", "--run-dir", os.path.join(self.run_dir, "server"), "--robots", ids,
            "--completion", "0.99", "--time-limit", "600", "--listen", ep, "--config", cfg],
            env, r"state_server ready")
        for rid in self.robots:
            self.reach(f"r{rid}", srv, 7447)
        hil = self._start("srv", "hil_stub", py + [
            "hil_stub", "--robots", str(len(self.robots)), "--time-scale", "1", "--seed", "1",
            "--run-dir", os.path.join(self.run_dir, "hil"), "--vrpn-port", "0", "--world", SMALL_WORLD],
            env, r"hil_stub ready")
        ptys, vrpn = {}, None
        for line in hil.lines:
            if (m := _PTY.search(line)):
                ptys[int(m.group(1))] = (m.group(2), m.group(4))
            elif (m := _VRPN.search(line)):
                vrpn = f"{m.group(1)}:{m.group(2)}"
            elif line.startswith("control "):
                self.control = line.split(" ", 1)[1].strip()
        assert vrpn and self.control and all(r in ptys for r in self.robots), hil.tail()
        argv = py + ["tracking_bridge", "--connect", ep, "--bus-prefix", "mas", "--preset", "sim",
                     "--arena", f"{arena.width:g}x{arena.length:g}"]
        for rid in self.robots:
            argv += ["--source", f"vrpn://{ptys[rid][0]}@{vrpn}", "--body", f"{ptys[rid][0]}={rid}"]
        self._start("srv", "tracking_bridge", argv, env, r"tracking_bridge ready")
        self.observer = self._start("srv", "observer", [sys.executable, "-u", os.path.join(
            os.path.dirname(__file__), "bus_observer.py"), ep], env, r"observer ready")
        for rid in self.robots:
            aenv = dict(env)
            if rid in self.skew:
                aenv["MAS_CLOCK_SKEW_S"] = repr(self.skew[rid])
            self.agents[rid] = self._start(f"r{rid}", f"agent_host_{rid}", [
                agent_binary(), "--robot-id", str(rid), "--device", ptys[rid][1], "--connect", ep,
                "--prefix", "mas", "--no-camera", "--control.status_period_s", "1"],
                aenv, r"agent_host .*ready")
        return self

    def reach(self, host: str, addr: str, port: int) -> None:
        """Wait until `host` can open a TCP connection to addr:port (a fresh bridge port may
        take a moment to forward), as a machine on a network that has just come up."""
        probe = ("import socket, sys, time\n"
                 "end = time.monotonic() + 30\n"
                 "while True:\n"
                 "    try:\n"
                 f"        socket.create_connection(({addr!r}, {port}), 1).close(); break\n"
                 "    except OSError as e:\n"
                 "        if time.monotonic() > end: sys.exit(f'{e}')\n"
                 "        time.sleep(0.1)\n")
        r = subprocess.run(self.net.wrap(host, [sys.executable, "-c", probe]), capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, f"{host} cannot reach {addr}:{port}: {r.stderr.strip()}"

    def stop(self) -> None:
        self.sup.stop_all(list(self.agents.values()) +
                          [c for c in reversed(self.sup.components) if c not in self.agents.values()])

    # --- observations (the HIL's sim time is the mission time at x1) ---------------------------
    def status(self) -> dict:
        return send_command(self.control, "status", timeout=5.0)

    def robot(self, st: dict, rid: int) -> dict:
        return next(r for r in st["robots"] if r["id"] == rid)

    def wait_until(self, cond, what: str, sim_s: float):
        """Poll the HIL until cond(status) is truthy; fail after `sim_s` of sim time (or the
        wall deadline, on a machine too loaded to advance the world). Returns (status, value)."""
        st = self.status()
        end, wall_end = st["sim_time"] + sim_s, time.monotonic() + WALL_DEADLINE + sim_s
        while True:
            v = cond(st)
            if v:
                return st, v
            if st["sim_time"] > end or time.monotonic() > wall_end:
                raise AssertionError(f"{what}: not within {sim_s} s of sim time (at {st['sim_time']:.2f} s)\n"
                                     + "\n".join(f"--- {c.name}\n{c.tail(8)}" for c in self.sup.components))
            time.sleep(0.02)
            st = self.status()

    def stamp_errors(self, rid: int) -> list[float]:
        """Telemetry stamps of robot `rid` minus the server host's clock at receipt (s)."""
        out = []
        for line in list(self.observer.lines):
            w = line.split()
            if len(w) == 3 and w[0] == "telemetry" and w[1] == str(rid):
                out.append(float(w[2]))
        return out

    def wait_log(self, rid: int, pattern: str, sim_s: float = 30.0) -> re.Match:
        pat = re.compile(pattern)
        found = {}

        def seen(_st):
            for line in list(self.agents[rid].lines):
                if (m := pat.search(line)):
                    found["m"] = m
                    return True
            return False
        self.wait_until(seen, f"agent {rid} log line /{pattern}/", sim_s)
        return found["m"]


def moved(a: dict, b: dict) -> float:
    return math.hypot(b["x"] - a["x"], b["z"] - a["z"])


def stopped(r: dict) -> bool:
    return tuple(r["speeds"]) == (0, 0)
