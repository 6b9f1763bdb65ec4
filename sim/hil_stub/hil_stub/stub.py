"""The running world: one sim thread steps physics (fixed dt), every firmware, the links, IR and
mocap, paced so sim time = time_scale x wall time on the shared mission clock
(mas_protocol.clock.MissionClock, protocol/bus.md "Clock"). Stub is the Python API.

The per-step work runs in the native world (hil_stub.native, C++) by default: the sim thread
hands it chunks of steps (at most IO_MAX_SIM_S, split at mocap samples) with the GIL released,
then services the ptys, bootloaders and mocap in Python. world_impl="python" runs the
reference Python models step by step instead (tests and the benchmark compare the two)."""
from __future__ import annotations

import copy
import math
import os
import random
import select
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from mas_protocol.clock import MissionClock

from .control import ControlServer
from .physics.collide import Collider
from .robot.virtual_epuck import VirtualEpuck
from .sensors.camera import Camera
from .sensors.ir import IrSensors
from .sensors.scene import Scene
from .tracking.streamer import MocapStreamer
from .tracking.sinks import AsyncSink, NatNetSink, VrpnSink
from .world import model as m
from .world.generator import add_robots
from .world.loader import default_world

IO_WALL_S = 0.001     # the ptys are serviced every 1 ms of wall time (at least every physics step)
IO_MAX_SIM_S = 0.005  # ... and at least every 5 ms of sim time, however fast the clock runs


class Stub:
    """A world with N virtual e-pucks. Thread-safe API: every call takes the sim lock."""

    def __init__(self, world: m.World | None = None, robots: int | None = None,
                 time_scale: float | None = None, seed: int = 0, run_dir: str | Path | None = None,
                 vrpn_port: int | None = 0, natnet_port: int | None = None,
                 natnet_multicast: str | None = None, host: str = "127.0.0.1",
                 boot_window: float | None = None, firmware_lib: str | None = None,
                 pace: bool = True, clock: MissionClock | None = None, log=None,
                 bus_connect: str | None = None, bus_config: str | None = None, bus_prefix: str = "mas",
                 bus: bool = False, world_impl: str | None = None, link_profile: str | None = None):
        world_impl = world_impl or os.environ.get("MAS_HIL_WORLD", "native")
        if world_impl not in ("native", "python"):
            raise ValueError("world_impl: 'native' or 'python'")
        self.world_impl = world_impl
        self.world = copy.deepcopy(world) if world is not None else default_world()
        if robots is not None:
            if robots < len(self.world.robots):
                self.world.robots = self.world.robots[:robots]
            else:
                add_robots(self.world, robots, random.Random(seed))
        if boot_window is not None:
            self.world.link.boot_window = boot_window
        if link_profile is not None:          # every robot, overriding the world file
            self.world.link.profile = link_profile
            for r in self.world.robots:
                r.link_profile = None
        self.clock = clock or MissionClock(scale=time_scale)
        self.scale = self.clock.scale
        self.seed = seed
        self.pace = pace
        self.host = host
        self.vrpn_port = vrpn_port
        self.natnet_port = natnet_port
        self.natnet_multicast = natnet_multicast
        self.firmware_lib = firmware_lib
        # Heartbeats on the Zenoh bus, when asked for (bus=True or an endpoint/config given).
        self.bus_args = (bus_connect, bus_config, bus_prefix) if (bus or bus_connect or bus_config) else None
        self.heartbeat = None
        self.log = log or (lambda msg: None)
        self._tmp = None
        if run_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="hil_stub-")
            run_dir = self._tmp.name
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        from .robot.profiles import load_profile
        profiles = {load_profile(r.link_profile or self.world.link.profile).name for r in self.world.robots} \
            if self.world.robots else {load_profile(self.world.link.profile).name}
        if world_impl == "python" and any(r.camera_orientation for r in self.world.robots):
            raise ValueError("the Python reference world renders upright cameras only (camera_orientation 0)")
        if world_impl == "python" and profiles != {"ideal"}:
            raise ValueError("the Python reference world models only the ideal link: use link_profile='ideal' "
                             "(or the native world)")
        self.scene = Scene(self.world)
        self.native = None
        if world_impl == "native":
            from . import native
            self.native = native.build(self.world)
        else:
            self.collider = Collider(self.scene, self.world.physics.robot_radius)
            self.ir = IrSensors(self.world, self.scene)
            self.camera = Camera(self.world, self.scene)
        self.dt = self.world.physics.dt
        self.ticks = VirtualEpuck.ticks_for(self.dt)
        self.t = 0.0                 # sim seconds since start
        self.steps = 0
        self.robots: list[VirtualEpuck] = []
        self.vrpn = self.natnet = self.mocap = self.control = None
        self.sinks: list = []
        self._stopped = False
        self.lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self.error: BaseException | None = None
        self.lag = 0.0               # how far sim time trails the mission clock (sim s)
        self._next_ir = 0.0
        self._completed = {}
        self._polled: tuple[int, ...] | None = None
        self._poller = None

    # --- life cycle ---------------------------------------------------------------------
    def start(self) -> "Stub":
        for i, spec in enumerate(self.world.robots):
            r = VirtualEpuck(spec, self.world, self.run_dir, self.seed * 1000 + i, self._render, self.firmware_lib,
                             native=self.native)
            self.robots.append(r)
        sinks = []
        if self.vrpn_port is not None:
            from .mocap import VrpnServer
            self.vrpn = VrpnServer(host=self.host, port=self.vrpn_port).start()
            sinks.append(AsyncSink(VrpnSink(self.vrpn, clock=self.clock)))
        if self.natnet_port is not None:
            from .mocap import NatNetServer
            self.natnet = NatNetServer(host=self.host, command_port=self.natnet_port, data_port=0,
                                       multicast_group=self.natnet_multicast).start()
            sinks.append(AsyncSink(NatNetSink(self.natnet, clock=self.clock)))
        self.mission0 = self.clock.now()
        self.sinks = sinks
        self.mocap = MocapStreamer(self.world, [r.name for r in self.robots], sinks, self.seed, self.mission0)
        for r in self.robots:
            r.start(0.0)
            self._completed[r.id] = 0
        self.control = ControlServer(self, self.run_dir / "control.sock").start()
        if self.bus_args:
            from .heartbeat import Heartbeater
            connect, config, prefix = self.bus_args
            self.heartbeat = Heartbeater(self, connect, config, prefix)
        self._thread = threading.Thread(target=self._run, name="hil-sim", daemon=True)
        self._thread.start()
        self._ready.set()
        return self

    def stop(self) -> None:
        """Stop the world and release everything; safe to call more than once."""
        if self._stopped:
            return
        self._stopped = True
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self.control:
            self.control.stop()
            self.control = None
        if self.heartbeat:
            self.heartbeat.stop()
            self.heartbeat = None
        with self.lock:
            for r in self.robots:
                if r.flash.sessions:
                    r.write_flash_dump()
                r.close()
            self.robots = []
        for sink in self.sinks:
            sink.stop()
        for s in (self.vrpn, self.natnet):
            if s:
                s.stop()
        if self._tmp:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # --- sim thread -----------------------------------------------------------------------
    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                chunk = max(self.dt, min(IO_WALL_S * self.scale, IO_MAX_SIM_S))
                if self.pace:
                    target = (self.clock.now() - self.mission0)
                    ahead = self.t - target
                    if ahead > 0:
                        time.sleep(min(ahead / self.scale, 0.01))
                        continue
                    self.lag = -ahead
                    end = min(target, self.t + chunk)
                else:
                    end = self.t + chunk
                with self.lock:
                    n = max(1, int(round((end - self.t) / self.dt)))
                    if self.native is not None:
                        self._run_native(n)
                    else:
                        for _ in range(n):
                            self._step()
                    readable = self._readable()
                    if self.native is not None:
                        self._io_native(readable)
                    for r in self.robots:
                        if self.native is None:
                            r.io(self.t, r.pty.master in readable)
                        if r.flash.completed != self._completed[r.id]:
                            self._completed[r.id] = r.flash.completed
                            r.write_flash_dump()
                    self.mocap.flush(self.t)
        except BaseException as e:      # recorded for the API and the CLI; the world stops
            self.error = e
            self.log(f"hil_stub: sim thread failed: {e!r}")
            raise

    def _readable(self) -> set[int]:
        """Pty masters with bytes from the host: one poll for all robots (a failed read per
        robot per chunk cost more than the world's steps)."""
        fds = tuple(r.pty.master for r in self.robots if r.pty.up)
        if fds != self._polled:
            self._poller = select.poll()
            for fd in fds:
                self._poller.register(fd, select.POLLIN)
            self._polled = fds
        return {fd for fd, _ in self._poller.poll(0)}

    def _io_native(self, readable: set[int]) -> None:
        """The ptys' bytes in and out for every robot in one native call."""
        t = self.t
        inbound = []
        for i, r in enumerate(self.robots):
            if not r.pty.up:
                if r.reopen_at is not None and t >= r.reopen_at:
                    r.reopen_at = None
                    r.pty.open()
            elif r.pty.master in readable:
                data = r.pty.read()
                if data:
                    inbound.append((i, data))
        for i, data in self.native.exchange(inbound, t):
            pty = self.robots[i].pty
            if pty.up:                  # nobody connected: what the robot sends is lost
                pty.write(data)

    def _run_native(self, n: int) -> None:
        """n physics steps in the native world, stopping for every mocap sample due."""
        from .native import poses
        w = self.native
        while n > 0:
            done, resets, booting = w.run(n, self.mocap.next_t)
            n -= done
            self.steps = w.steps
            self.t = w.t
            if resets or booting:
                by_robot: dict[int, list[float]] = {}
                for i, tr in resets:
                    by_robot.setdefault(i, []).append(tr)
                for i in set(booting) | set(by_robot):
                    self.robots[i].after_steps(self.t, by_robot.get(i, ()))
            if self.mocap.due(self.t):
                self.mocap.sample(self.t, poses(w))

    def _step(self) -> None:
        self.steps += 1
        self.t = self.steps * self.dt
        t, dt = self.t, self.dt
        for r in self.robots:
            r.step(t, dt, self.ticks)
        self.collider.resolve([r.body for r in self.robots])
        if t >= self._next_ir:
            self._next_ir += 1.0 / self.world.ir.rate_hz
            for r in self.robots:
                others = [(o.body.x, o.body.z) for o in self.robots if o is not r]
                r.set_ir(self.ir.read(r.body.x, r.body.z, r.body.phi, others, r.nprng, key=r.id))
        if self.mocap.due(t):
            self.mocap.sample(t, [r.body for r in self.robots])

    def _render(self, robot: VirtualEpuck, req: dict) -> bytes:
        others = [(o.body.x, o.body.z, o.spec.colour) for o in self.robots if o is not robot]
        b = robot.body
        return self.camera.frame_bytes(b.x, b.z, b.phi, others, req["mode"], req["width"], req["height"],
                                       req["zoom"], req["x0"], req["y0"], robot.nprng)

    # --- API ------------------------------------------------------------------------------
    def robot(self, rid: int) -> VirtualEpuck:
        for r in self.robots:
            if r.id == rid:
                return r
        raise KeyError(f"no robot with id {rid}")

    def _index(self, rid: int) -> int:
        return self.robots.index(self.robot(rid))

    def sim_time(self) -> float:
        return self.t

    def mission_time(self) -> float:
        """Mission clock time (s) of the current sim time."""
        return self.mission0 + self.t

    def set_faults(self, rid: int, **kw) -> dict:
        """Change a robot's link faults now: corrupt_rate, drop_rate, latency_ms, direction, frozen."""
        with self.lock:
            f = self.robot(rid).faults
            for k, v in kw.items():
                if not hasattr(f, k):
                    raise KeyError(f"unknown fault '{k}'")
                if k == "direction":
                    if v not in ("tx", "rx", "both"):
                        raise ValueError("direction: one of tx, rx, both")
                elif k == "frozen":
                    v = v if isinstance(v, bool) else str(v).lower() in ("1", "true", "yes", "on")
                else:
                    v = float(v)
                    if v < 0 or (k != "latency_ms" and v > 1) or not math.isfinite(v):
                        raise ValueError(f"{k}: out of range")
                setattr(f, k, v)
            self.robot(rid).faults_changed()
            return dict(vars(f))

    def freeze(self, rid: int, frozen: bool = True) -> None:
        """The robot stops responding (firmware and motors halt) until thawed."""
        self.set_faults(rid, frozen=frozen)

    def hang_up(self, rid: int, duration: float | None = 1.0) -> None:
        """Close the robot's pty; it reappears (same symlink, maybe a new /dev/pts) after
        `duration` sim seconds, never if None (then call reconnect)."""
        with self.lock:
            self.robot(rid).hang_up(self.t, duration)

    def reconnect(self, rid: int) -> str:
        with self.lock:
            r = self.robot(rid)
            if not r.pty.up:
                r.reopen_at = None
                r.pty.open()
            return r.pty.device

    def mocap_dropout(self, rid: int, duration: float) -> None:
        with self.lock:
            self.mocap.dropout(self._index(rid), self.t, duration)

    def stick_ir(self, rid: int, sensor: int, reflected: int | None) -> None:
        """IR sensor `sensor` (0..7) of a robot reads `reflected` (0..4095) whatever is in front
        of it, as a broken sensor would; None: the world decides again. Native world only."""
        with self.lock:
            if self.native is None:
                raise ValueError("sensor faults need the native world")
            r = self.robot(rid)
            self.native.set_ir_stuck(r.native[1], int(sensor), -1 if reflected is None else int(reflected))

    def kill_camera(self, rid: int, dead: bool = True) -> None:
        """A dead camera: every frame is black (the firmware still answers). Native world only."""
        with self.lock:
            if self.native is None:
                raise ValueError("sensor faults need the native world")
            self.native.set_camera_dead(self.robot(rid).native[1], bool(dead))

    def teleport(self, rid: int, x: float, z: float, phi: float) -> None:
        """Put a robot somewhere (collisions resolve it out of solids at the next step)."""
        with self.lock:
            b = self.robot(rid).body
            b.x, b.z, b.phi = float(x), float(z), float(phi)

    def power_cycle(self, rid: int) -> None:
        with self.lock:
            self.robot(rid).enter_bootloader(self.t)

    def flash_log(self, rid: int) -> dict:
        with self.lock:
            return self.robot(rid).flash.to_json()

    def status(self) -> dict:
        with self.lock:
            return {"sim_time": self.t, "time_scale": self.scale, "lag": self.lag,
                    "vrpn": self.vrpn_endpoint(), "natnet": self.natnet_endpoint(),
                    "mocap_sent": self.mocap.sent if self.mocap else 0,
                    "robots": [r.status() for r in self.robots]}

    def vrpn_endpoint(self) -> str | None:
        return f"{self.host}:{self.vrpn.port}" if self.vrpn else None

    def natnet_endpoint(self) -> str | None:
        return f"{self.host}:{self.natnet.command_port}" if self.natnet else None

    def wait_sim(self, seconds: float, timeout: float | None = None) -> None:
        """Block until `seconds` more sim time have passed (tests)."""
        end = self.t + seconds
        deadline = time.monotonic() + (timeout if timeout is not None else 10 + 3 * seconds / self.scale)
        while self.t < end:
            if self.error:
                raise RuntimeError("sim thread failed") from self.error
            if time.monotonic() > deadline:
                raise TimeoutError(f"sim time stuck at {self.t:.3f} s")
            time.sleep(0.002)


def start_world(**kw) -> Stub:
    """Build and start a Stub (see Stub's arguments); call .stop() when done."""
    return Stub(**kw).start()
