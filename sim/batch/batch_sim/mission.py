"""One batch mission: world physics and sensors (the HIL's native world, hil_stub.native), map
engine (state_server) and the hybrid controller (agent_core, the C++ library) stepped in
lockstep at the control rate. world_impl="python" runs the HIL's Python reference models
instead (tests compare the two)."""
from __future__ import annotations

import copy
import math
import random
from dataclasses import dataclass, field

import numpy as np

import agent_core as ac
from hil_stub.physics.collide import Collider
from hil_stub.physics.drive import CM_PER_STEP, Body, Drive
from hil_stub.sensors.camera import Camera
from hil_stub.sensors.ir import IrSensors
from hil_stub.sensors.scene import Scene
from hil_stub.world import model as m
from hil_stub.world.generator import add_robots
from mas_protocol.bus import quantise
from state_server import config as server_config
from state_server.engine import MapEngine

from .robot_ir import robot_ir


@dataclass
class MissionSpec:
    """What one run is: world, robots, seed, controller and server settings. Units: seconds of
    simulated time, Hz, cm."""
    world: m.World
    robots: int = 3
    seed: int = 0
    completion: float = 0.75
    time_limit_s: float = 1800.0
    control_hz: float = 10.0          # thesis control step; the state server steps with it
    substeps: int = 10                # physics steps per control step
    # Control steps per camera frame; may be fractional (4.305 over the bluetooth profile: a frame
    # is taken at the first step at or after each multiple of it, so the mean rate is the link's).
    camera_every: float = 4
    # Control steps between taking a frame and handing its detections to the controller (which
    # places them from the pose it has then; fractional: the first step at or after it): over a
    # real link a frame arrives a transfer time after it was taken (camera_link(profile) derives
    # both figures from a link profile).
    camera_delay_steps: float = 0
    # Share of camera frames whose detections never reach the controller (1.0: the camera runs,
    # no detection arrives), drawn per frame from the run's seed: a lossy link's frames.
    detection_drop: float = 0.0
    camera: bool = True
    # {"controller": "thesis"} picks a named configuration (agent_core.CONTROLLER_PRESETS, default
    # "default"); other keys override fields, e.g. {"planner.charge.q_max": 0.5, "detector.min_width_px": 8}
    controller: dict = field(default_factory=dict)
    server_cfg: server_config.Config | None = None
    record_every: int = 10            # control steps between explored-cells samples
    world_impl: str = "native"        # "native" (hil_world) or "python" (the reference models)
    # Mission seconds at which each robot's agent starts stepping (robots beyond the list: 0).
    # In the full stack the agent hosts start one after another and each first calibrates its
    # IR over the link (2.6 s of robot time each), so robot k first moves about 2.6 (k + 1) s
    # after the mission clock started; until then it stands at its start pose, seen by the
    # others and by the map. Measure a run's with tools/mas/bench/agreement.py.
    start_s: tuple = ()
    # Keep the final occupancy plane in the result (MissionResult.final_p; batch_sim.map_accuracy
    # scores it against the world). Off by default: studies keep rows, not planes.
    keep_map: bool = False


@dataclass
class MissionResult:
    completed: bool
    time_to_complete_s: float | None
    mission_time_s: float
    explored_fraction: float
    steps: int
    robots: int
    seed: int
    dist_left_cm: list[float]
    dist_right_cm: list[float]
    prox_detections: int
    image_detections: int
    explored_curve: list[tuple[float, float]]    # (mission s, explored fraction)
    trajectories: dict[int, list[tuple[float, float]]]
    escapes: list[int] = field(default_factory=list)            # escapes started, per robot
    # {"t", "robot_id", "start", "x_cm", "z_cm" (where it started or ended), "trigger" (StuckTrigger
    # bits), "side" (wall following: +1 wall on the right), "reason"}
    escape_events: list[dict] = field(default_factory=list)
    camera_frames: list[int] = field(default_factory=list)      # frames taken, per robot
    final_p: np.ndarray | None = None                           # occupancy at the end (MissionSpec.keep_map)

    @property
    def total_escapes(self) -> int:
        return int(sum(self.escapes))

    @property
    def total_distance_cm(self) -> float:
        return float(sum((l + r) / 2 for l, r in zip(self.dist_left_cm, self.dist_right_cm)))

    @property
    def wheel_ratio(self) -> float | None:
        l, r = sum(self.dist_left_cm), sum(self.dist_right_cm)
        return l / r if r > 0 else None


def _set_param(params, dotted: str, value) -> None:
    """'planner.charge.q_max' -> params.planner.charge.q_max = value (names are checked)."""
    obj = params
    parts = dotted.split(".")
    for p in parts[:-1]:
        if not hasattr(obj, p):
            raise KeyError(f"unknown controller parameter '{dotted}'")
        obj = getattr(obj, p)
    if not hasattr(obj, parts[-1]):
        raise KeyError(f"unknown controller parameter '{dotted}'")
    setattr(obj, parts[-1], value)
    # pybind11 returns copies of nested structs: write them back up the chain.
    chain = [params]
    for p in parts[:-1]:
        chain.append(getattr(chain[-1], p))
    setattr(chain[-1], parts[-1], value)
    for k in range(len(parts) - 2, -1, -1):
        setattr(chain[k], parts[k], chain[k + 1])


def camera_link(profile, control_hz: float = 10.0, sensor_hz: float = 20.0,
                frame_bytes: int = 3203, pace_bps: float | None = None) -> tuple[float, float]:
    """(camera_every, camera_delay_steps) that model streaming 40x40 RGB565 frames over a link
    profile (hil_stub.robot.profiles), as the firmware streams them (epk_stream.c): it takes
    the next frame as soon as the last chunk of the previous one has left its buffer, so frames
    come one wire time of a frame apart (the link's rate beside `sensor_hz` sensor packets,
    LinkProfile.stream_frame_seconds). A frame reaches the host after its own wire time, behind
    what the radio's buffer still holds of the previous frame then (buffer_bytes, at the same
    rate) and one radio latency; the agent host detects on it in the control step after the one
    it arrived in (agent.cpp: the frame read while filling a step is used by the next).
    pace_bps: the firmware's byte budget when the host paces the stream below the radio's rate
    (the agent host's automatic pacing picks 95 % of what arrives): frames then come at that
    rate and the radio's buffer stays empty, so their delay has no buffer term."""
    if control_hz <= 0 or sensor_hz < 0 or (pace_bps is not None and not pace_bps > sensor_hz * 28):
        raise ValueError("camera_link: control_hz > 0, sensor_hz >= 0, pace_bps above the sensor packets' rate")
    paced = pace_bps is not None and pace_bps < min(11520.0, profile.throughput)
    if paced:
        frame_s = frame_bytes / (pace_bps - sensor_hz * 28)
    else:
        frame_s = profile.stream_frame_seconds(sensor_hz, frame_bytes)
    delay_s = frame_s + 1.0 / control_hz
    if profile.radio and paced:
        delay_s += profile.latency_ms / 1000.0
    elif profile.radio:
        rate = max(min(11520.0, profile.throughput) - sensor_hz * 28, 1.0)
        delay_s += min(profile.buffer_bytes, frame_bytes) / rate + profile.latency_ms / 1000.0
    return control_hz * frame_s, control_hz * delay_s


def controller_params(overrides: dict, rows: int, cols: int, cell: float):
    """The controller's parameters: the named configuration overrides["controller"] (default
    "default") with the other overrides applied; "detector.*" keys go to detector_params()."""
    name = overrides.get("controller", "default")
    p = ac.controller_preset(str(name))          # ValueError naming the choices if unknown
    for k, v in overrides.items():
        if k != "controller" and not k.startswith("detector."):
            _set_param(p, k, v)
    p.grid_rows, p.grid_cols, p.grid_cell_cm = rows, cols, cell
    err = p.validate()
    if err:
        raise ValueError(err)
    return p


def detector_params(overrides: dict):
    """Camera detector parameters: the agent host's [detector] defaults with the "detector.<key>"
    overrides applied (unknown keys are errors, as in the agent host's configuration)."""
    d = ac.DetectorParams()
    for k, v in overrides.items():
        if k.startswith("detector."):
            name = k.split(".", 1)[1]
            if not name or name.startswith("_") or not hasattr(d, name):
                raise KeyError(f"unknown controller parameter '{k}'")
            setattr(d, name, v)
    return d


class NativePhysics:
    """The batch's world: the HIL's native world without firmware."""

    def __init__(self, world: m.World, drives: list[Drive], seed: int):
        from hil_stub import native
        self.w = native.build(world)
        for i, (r, d) in enumerate(zip(world.robots, drives)):
            self.w.add_robot(*r.start, d.dR, d.dL, d.dB, list(r.colour), native.link_rate(world), seed * 1000 + i)
        self.bodies = self.poses()

    def poses(self):
        from hil_stub.native import poses
        return poses(self.w)

    def ir(self, k: int) -> list[tuple[float, float]]:
        """(ambient, reflected) per sensor, with noise: what the host port hands the firmware."""
        return self.w.ir(k)

    def render(self, k: int) -> np.ndarray:
        return self.w.render(k)

    def drive(self, speeds, dt: float, substeps: int):
        return self.w.drive(speeds, dt, substeps)


class PythonPhysics:
    """The same through the HIL's Python reference models (slow; for comparisons)."""

    def __init__(self, world: m.World, drives: list[Drive], seed: int):
        self.world, self.drives = world, drives
        scene = Scene(world)
        self.collider = Collider(scene, world.physics.robot_radius)
        self.ir_model = IrSensors(world, scene)
        self.cam = Camera(world, scene)
        self.nprng = np.random.default_rng(seed)
        self.bodies = [Body(*r.start) for r in world.robots]
        self.ids = [r.id for r in world.robots]

    def poses(self):
        return self.bodies

    def ir(self, k: int) -> list[tuple[float, float]]:
        b = self.bodies[k]
        others = [(o.x, o.z) for j, o in enumerate(self.bodies) if j != k]
        return list(self.ir_model.read(b.x, b.z, b.phi, others, self.nprng, key=self.ids[k]))

    def render(self, k: int) -> np.ndarray:
        b = self.bodies[k]
        others = [(o.x, o.z, self.world.robots[j].colour) for j, o in enumerate(self.bodies) if j != k]
        return self.cam.render(b.x, b.z, b.phi, others, 40, 40, 8, -1, -1, self.nprng)

    def drive(self, speeds, dt: float, substeps: int):
        dist = [[0.0, 0.0] for _ in self.bodies]
        for _ in range(substeps):
            for k, (b, d) in enumerate(zip(self.bodies, self.drives)):
                sl, sr = speeds[k][0] * dt, speeds[k][1] * dt
                d.advance(b, sl, sr)
                dist[k][0] += sl * CM_PER_STEP
                dist[k][1] += sr * CM_PER_STEP
            self.collider.resolve(self.bodies)
        return dist


def run_mission(spec: MissionSpec) -> MissionResult:
    world = copy.deepcopy(spec.world)
    rng = random.Random(spec.seed)
    if spec.robots < len(world.robots):
        world.robots = world.robots[:spec.robots]
    elif spec.robots > len(world.robots):
        add_robots(world, spec.robots, rng)
    cfg = copy.deepcopy(spec.server_cfg) if spec.server_cfg else server_config.Config()
    cfg.arena.width_cm, cfg.arena.length_cm = world.arena.width, world.arena.length
    cfg.coverage.completion = spec.completion
    engine = MapEngine(cfg)
    rows, cols, cell = cfg.arena.rows, cfg.arena.cols, cfg.arena.cell_cm

    irs = [robot_ir(r, i) for i, r in enumerate(world.robots)]   # ValueError: an agent key not modelled
    drives = [Drive(r.odometry or world.odometry, rng) for r in world.robots]
    if spec.world_impl == "native":
        physics = NativePhysics(world, drives, spec.seed)
    elif spec.world_impl == "python":
        physics = PythonPhysics(world, drives, spec.seed)
    else:
        raise ValueError("world_impl: 'native' or 'python'")
    bodies = physics.bodies
    ids = [r.id for r in world.robots]
    params = controller_params(spec.controller, rows, cols, cell)
    ctrls = [ac.HybridController(params) for _ in ids]
    for k, c in enumerate(ctrls):                  # each robot its own random-walk stream
        p = c.params
        p.escape.seed = (spec.seed * 1000 + k) & 0xFFFFFFFF
        if irs[k].thresholds is not None:
            p.avoidance.thresholds = irs[k].thresholds
        c.params = p
    for k, s in enumerate(irs):                    # the agent hosts' start-up IR calibration
        s.start_up(lambda k=k: physics.ir(k))
    agent_q = params.planner.agent_charge
    det_params = detector_params(spec.controller)
    if not 0.0 <= spec.detection_drop <= 1.0:
        raise ValueError(f"detection_drop must be in [0, 1], got {spec.detection_drop:g}")
    drop_rng = random.Random(spec.seed * 7919 + 17)   # its own stream: other draws stay as without it

    dt = 1.0 / spec.control_hz
    sub = dt / spec.substeps
    n = len(ids)
    dist_l, dist_r = [0.0] * n, [0.0] * n
    prox = img = 0
    curve: list[tuple[float, float]] = [(0.0, 0.0)]
    traj: dict[int, list[tuple[float, float]]] = {i: [] for i in ids}
    max_steps = int(spec.time_limit_s * spec.control_hz)
    completed_at = None
    escape_events: list[dict] = []
    in_flight: list[list[tuple[float, list]]] = [[] for _ in ids]   # (due step, detections) per robot
    if spec.camera and not (spec.camera_every >= 1 and spec.camera_delay_steps >= 0):
        raise ValueError(f"camera_every must be >= 1 and camera_delay_steps >= 0, got "
                         f"{spec.camera_every:g} and {spec.camera_delay_steps:g}")
    # Each robot's next frame, in control steps: robot k starts at step k mod the period (the
    # period's own step for k = 0), as an integer period always did.
    starts = [float(spec.start_s[k]) if k < len(spec.start_s) else 0.0 for k in range(n)]
    if not all(math.isfinite(v) and v >= 0 for v in starts):
        raise ValueError(f"start_s must be finite mission seconds >= 0, got {spec.start_s!r}")
    phases = max(1, int(spec.camera_every))
    next_frame = [float(k % phases or spec.camera_every) for k in range(n)]
    frames = [0] * n
    started = [0] * n                              # the step each agent started at
    step = 0
    for step in range(1, max_steps + 1):
        occ = quantise(engine.grid.p)
        vis = np.minimum(engine.grid.visits, 255).astype(np.uint8)
        speeds = []
        bodies = physics.poses()
        for k, rid in enumerate(ids):
            b = bodies[k]
            if (step - 1) * dt < starts[k] - 1e-9:     # its agent is not up yet: it stands
                speeds.append((0, 0))
                continue
            if not started[k]:                         # its camera starts with its agent
                started[k] = step
                next_frame[k] = max(next_frame[k], step + (k % phases))
            irv = irs[k].controller(physics.ir(k))  # the firmware's prox = ambient - lit, less offsets
            peers = [ac.Peer(ids[j], ac.Pose2(o.x, o.z, o.phi), agent_q) for j, o in enumerate(bodies) if j != k]
            dets = None
            if spec.camera and step >= next_frame[k] - 1e-9:
                next_frame[k] += spec.camera_every
                frames[k] += 1
                view = physics.render(k)
                targets = list(ac.detect_targets(view, det_params).targets)
                if not (spec.detection_drop and drop_rng.random() < spec.detection_drop):
                    in_flight[k].append((step + spec.camera_delay_steps, targets))
            if in_flight[k] and in_flight[k][0][0] <= step + 1e-9:
                dets = in_flight[k].pop(0)[1]
            # Each controller's clock starts at 0 when its agent starts (a first step at, say, 5.3 s
            # made agent_core's StuckDetector read a null sample when its 60 s window first
            # filled: float rounding; see the report of this change).
            out = ctrls[k].step(irv, ac.Pose2(b.x, b.z, b.phi), 0.0, True, peers, occ, vis, cell, 0.0, 0.0,
                                engine.coverage_n, dets, time_s=(step - started[k]) * dt)
            speeds.append(irs[k].wheels(out.speeds.left, out.speeds.right))
            ev = out.escape_event
            if ev is not None:
                escape_events.append({"t": round((step - 1) * dt, 3), "robot_id": rid, "start": ev.start,
                                      "x_cm": round(ev.x, 1), "z_cm": round(ev.z, 1), "trigger": int(ev.trigger),
                                      "side": int(ev.side), "reason": ev.reason})
            entries = [(o.sensor, o.x, o.z) for o in out.observations]
            for s, _x, _z in entries:
                prox += s == 1
                img += s == 2
            if entries:
                engine.queue_observation(rid, entries)
        for k, (dl, dr) in enumerate(physics.drive(speeds, sub, spec.substeps)):
            dist_l[k] += dl
            dist_r[k] += dr
        bodies = physics.poses()
        res = engine.step(poses=[(rid, b.x, b.z) for rid, b in zip(ids, bodies)], summary=False)
        if step % spec.record_every == 0:
            curve.append((step * dt, res.explored_fraction))
            for rid, b in zip(ids, bodies):
                traj[rid].append((b.x, b.z))
        if res.completed_now:
            completed_at = step
            curve.append((step * dt, res.explored_fraction))
            break
    return MissionResult(
        completed=completed_at is not None,
        time_to_complete_s=completed_at * dt if completed_at else None,
        mission_time_s=step * dt, explored_fraction=engine.explored_fraction, steps=step,
        robots=n, seed=spec.seed, dist_left_cm=dist_l, dist_right_cm=dist_r,
        prox_detections=int(prox), image_detections=int(img), explored_curve=curve, trajectories=traj,
        escapes=[int(c.escapes) for c in ctrls], escape_events=escape_events, camera_frames=frames,
        final_p=engine.grid.p.copy() if spec.keep_map else None)
