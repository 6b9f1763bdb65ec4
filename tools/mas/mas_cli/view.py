"""Live view of a mission in Foxglove (`epuck-mas sim --view`, `lab --view`): a bus subscriber
that republishes the shared map, the robots' poses and trails, the camera detections and each
robot's status on the Foxglove SDK's WebSocket server (open ws://localhost:PORT in Foxglove).

It runs as its own process (`python -m mas_cli.view`), started by the tool like any component,
so neither its CPU nor a crash of its native server touches the mission. The bus path stays
cheap: a Zenoh callback decodes one payload (mas_protocol.bus, strict: a malformed one is
counted by reason and dropped) and stores it as the latest value; no callback publishes, waits
or does I/O. A publishing thread samples that state at fixed wall rates (robots 10 Hz, map and
status 2 Hz, trails 1 Hz) and hands messages to the SDK, which queues a bounded backlog per
Foxglove client and drops the oldest for a slow one. Grids and scene updates are not built
while no client subscribes. Of the keys it subscribes to, only obs and event are reliable with
congestion control BLOCK: those would wait on the viewer only once the socket buffers between
it and the state server were full; a viewer stopped (SIGSTOP) for two minutes did not slow a
mission, and the tests freeze it for 10 s.

Frames are those of the run's MCAP (state_server.mcap_log): Foxglove frame "arena" has x = arena
x, y = arena z, in metres, z up; a heading phi (from +x toward +z) is a yaw about +z. Topics:
  /map/occupancy     foxglove.Grid, fields occupancy (q = round(254 p)), explored (1 where
                     p < 0.4 or p > 0.6, the state server's default), visits (when published)
  /map/coverage      JSON: explored_fraction, coverage_count, step, seq, stamp (of each map)
  /robots            foxglove.SceneUpdate: one body (disc, heading arrow, id) per robot
  /robots/trails     foxglove.SceneUpdate: each robot's path (line strip)
  /robots/<id>/pose  foxglove.PoseInFrame
  /tf                foxglove.FrameTransform arena -> robot_<id>
  /detections        foxglove.SceneUpdate: camera targets the agents reported (latest 200)
  /status            JSON: run state, coverage, per robot heartbeat, mode, link, camera,
                     escapes, tracking; the viewer's own received and rejected counts
  /events            foxglove.Log: run events, robots dropped, escapes, cameras off
Message times are the mission clock (MAS_TIME_SCALE / MAS_TIME_ORIGIN, as every component).
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from mas_protocol import bus
from mas_protocol.rejects import RejectCounter

log = logging.getLogger("viewer")

FRAME = "arena"
TRAIL_POINTS = 1500          # per robot; when full, every other point is dropped (shape kept)
TRAIL_STEP_CM = 0.5          # a new trail point once the robot moved this far
MAX_TARGETS = 200
MAX_ROBOTS = 64              # without --robots, ids beyond this many are unknown_robot
MAX_HEARTBEATS = 256         # distinct heartbeat keys kept
ROBOT_HZ, MAP_HZ, STATUS_HZ, TRAIL_HZ = 10.0, 2.0, 2.0, 1.0
FREE_BELOW, OCCUPIED_ABOVE = 0.4, 0.6     # state_server CoverageConfig defaults
BODY_DIAMETER_M = 0.07
CAMERA_IDLE_S = 5.0          # wall s without a new image before the camera counts as idle
PALETTE = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16),
           (0.58, 0.4, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5),
           (0.74, 0.74, 0.13), (0.09, 0.75, 0.81)]
MODES = {0: "idle", 1: "planner", 2: "avoid", 3: "safety stop", 4: "done", 5: "escape"}
LINKS = {0: "down", 1: "up", 2: "reconnecting"}
STOPS = {1: "pose stale", 2: "link down", 4: "run complete", 8: "no map yet"}
STATES = {0: "starting", 1: "running", 2: "degraded", 3: "stopping"}
TRACKING = {0: "ok", 1: "stale", 2: "untracked", 3: "never seen", 4: "rate out of band"}
EVENTS = {1: "start", 2: "complete", 3: "abort", 4: "robot dropped", 5: "escape", 6: "camera off"}
ROLE_NAMES = {v: k for k, v in bus.ROLES.items()}


@dataclass
class RobotView:
    pose: object = None                 # latest bus.Pose
    trail: list = field(default_factory=list)   # [(x_cm, z_cm)]
    telemetry: object = None
    telemetry_stamps: deque = field(default_factory=lambda: deque(maxlen=20))
    tracking: object = None
    images: int = -1
    images_changed: float = 0.0         # monotonic time the image count last rose
    camera_off: str | None = None
    escapes: int = 0
    last_escape: str | None = None
    dropped: str | None = None


class LiveState:
    """What the viewer knows of the mission, fed by the Zenoh callbacks (on_sample) and read by
    the publisher (snapshot). Thread-safe; every method returns quickly."""

    def __init__(self, prefix: str, robots: list[int] | None = None, camera: bool = True):
        self.prefix = prefix.rstrip("/")
        self.known = set(robots) if robots else None
        self.camera = camera
        self.rejects = RejectCounter(log)
        self.received: dict[str, int] = {}
        self.robots: dict[int, RobotView] = {r: RobotView() for r in (robots or [])}
        self.map: bus.MapMsg | None = None
        self.map_version = 0
        self.targets: deque = deque(maxlen=MAX_TARGETS)     # (robot_id, x_cm, z_cm, stamp)
        self.targets_version = 0
        self.heartbeats: dict[str, tuple[object, float]] = {}   # "role/id" -> (Heartbeat, monotonic)
        self.run_event: bus.Event | None = None
        self.events: deque = deque(maxlen=100)              # not yet published
        self._lock = threading.Lock()

    # --- bus side -----------------------------------------------------------------------
    def on_sample(self, key: str, payload: bytes) -> None:
        """One bus sample: decode strictly by the key's kind; count and drop a bad one."""
        try:
            self._on_sample(key, payload)
        except bus.DecodeError as e:
            self.rejects.reject(e.reason, f"{key}: {e.detail}")
        except Exception as e:  # noqa: BLE001 - a viewer bug must not kill the subscriber
            self.rejects.reject("internal", f"{key}: {type(e).__name__}: {e}")

    def _robot(self, rid: int, key: str) -> RobotView | None:
        tail = key.rsplit("/", 1)[-1]
        if tail != str(rid):
            self.rejects.reject("bad_value", f"{key}: payload robot_id {rid} does not match the key")
            return None
        view = self.robots.get(rid)
        if view is None:
            if (self.known is not None and rid not in self.known) or len(self.robots) >= MAX_ROBOTS:
                self.rejects.reject("unknown_robot", f"{key}: robot {rid}")
                return None
            view = self.robots.setdefault(rid, RobotView())
        return view

    def _on_sample(self, key: str, payload: bytes) -> None:
        rel = key[len(self.prefix) + 1:] if key.startswith(self.prefix + "/") else key
        kind = rel.split("/", 1)[0]
        expect = {"pose": "P", "map": "M", "obs": "O", "telemetry": "T", "heartbeat": "H",
                  "event": "E", "tracking": "S"}.get(kind)
        if expect is None:
            return
        msg = bus.decode(payload, expect=expect)
        now = time.monotonic()
        with self._lock:
            if kind == "map":
                self.map = msg
                self.map_version += 1
            elif kind == "heartbeat":
                name = rel.split("/", 1)[1]
                if name not in self.heartbeats and len(self.heartbeats) >= MAX_HEARTBEATS:
                    self.rejects.reject("bad_value", f"{key}: more than {MAX_HEARTBEATS} heartbeat keys")
                    return
                self.heartbeats[name] = (msg, now)
            elif kind == "event":
                if rel != "event":      # an agent's own: event/agent/<id> (bus.md)
                    why = bus.agent_event_error(self.prefix, key, msg)
                    if why:
                        self.rejects.reject("bad_value", why)
                        return
                self._on_event(msg)
            else:
                view = self._robot(msg.robot_id, key)
                if view is None:
                    return
                if kind == "pose":
                    self._on_pose(view, msg)
                elif kind == "obs":
                    cams = [(msg.robot_id, e.x, e.z, msg.stamp) for e in msg.entries
                            if e.sensor == bus.SENSOR_CAMERA]
                    if cams:
                        self.targets.extend(cams)
                        self.targets_version += 1
                elif kind == "telemetry":
                    view.telemetry = msg
                    view.telemetry_stamps.append(msg.stamp)
                    if msg.images > view.images:
                        if view.images >= 0:
                            view.images_changed = now
                        view.images = msg.images
                elif kind == "tracking":
                    view.tracking = msg
            self.received[kind] = self.received.get(kind, 0) + 1

    @staticmethod
    def _on_pose(view: RobotView, p) -> None:
        view.pose = p
        if not p.tracking_valid:
            return
        t = view.trail
        if not t or math.hypot(p.x - t[-1][0], p.z - t[-1][1]) >= TRAIL_STEP_CM:
            t.append((p.x, p.z))
            if len(t) > TRAIL_POINTS:
                del t[1:-1:2]

    def _on_event(self, e) -> None:
        if e.robot_id != bus.NO_ROBOT and e.event in (bus.EVENT_ESCAPE, bus.EVENT_CAMERA_OFF,
                                                      bus.EVENT_ROBOT_DROPPED):
            view = self.robots.get(e.robot_id)
            if view is None and (self.known is None or e.robot_id in self.known) \
                    and len(self.robots) < MAX_ROBOTS:
                view = self.robots.setdefault(e.robot_id, RobotView())
            if view is not None:
                if e.event == bus.EVENT_ESCAPE:
                    view.escapes += 1
                    view.last_escape = e.reason
                elif e.event == bus.EVENT_CAMERA_OFF:
                    view.camera_off = e.reason
                else:
                    view.dropped = e.reason
        if e.event not in (bus.EVENT_ESCAPE, bus.EVENT_CAMERA_OFF):
            if e.event != bus.EVENT_ROBOT_DROPPED:
                self.run_event = e
        self.events.append(e)

    # --- publisher side -----------------------------------------------------------------
    def take_events(self) -> list:
        with self._lock:
            out = list(self.events)
            self.events.clear()
        return out

    def latest_map(self):
        with self._lock:
            return self.map, self.map_version

    def robot_poses(self) -> dict[int, object]:
        with self._lock:
            return {rid: v.pose for rid, v in self.robots.items() if v.pose is not None}

    def trails(self) -> dict[int, list]:
        with self._lock:
            return {rid: list(v.trail) for rid, v in self.robots.items() if v.trail}

    def latest_targets(self):
        with self._lock:
            return list(self.targets), self.targets_version

    def status(self, mission_now: float) -> dict:
        """The /status message: everything a user checks at a glance, JSON-ready."""
        now = time.monotonic()
        with self._lock:
            m, ev = self.map, self.run_event
            out = {"mission_time_s": None, "run": "waiting for the start event",
                   "explored_fraction": m.explored_fraction if m else None,
                   "coverage_count": m.coverage_count if m else None,
                   "map_step": m.step if m else None, "robots": [], "components": {}}
            if ev is not None:
                out["run"] = {1: "running", 2: "complete", 3: "aborted"}.get(ev.event, EVENTS.get(ev.event))
                if ev.reason:
                    out["run"] += f": {ev.reason}"
                started = ev.stamp - ev.mission_time
                out["mission_time_s"] = round(mission_now - started if ev.event == bus.EVENT_START
                                              else ev.mission_time, 2)
            for name, (hb, seen) in sorted(self.heartbeats.items()):
                out["components"][name] = {"state": STATES.get(hb.state, str(hb.state)),
                                           "age_s": round(now - seen, 2),
                                           "uptime_s": round(hb.uptime_ms / 1000.0, 1)}
            for rid in sorted(self.robots):
                out["robots"].append(self._robot_status(rid, self.robots[rid], now))
            out["viewer"] = {"received": dict(self.received), "rejected": self.rejects.snapshot()}
        return out

    def _robot_status(self, rid: int, v: RobotView, now: float) -> dict:
        hb = self.heartbeats.get(f"agent/{rid}")
        r: dict = {"id": rid,
                   "heartbeat": STATES.get(hb[0].state, str(hb[0].state)) if hb else "none",
                   "heartbeat_age_s": round(now - hb[1], 2) if hb else None}
        t = v.telemetry
        if t is not None:
            stamps = v.telemetry_stamps
            span = stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0
            r.update({"mode": MODES.get(t.mode, str(t.mode)), "link": LINKS.get(t.link, str(t.link)),
                      "stop_reasons": [n for bit, n in STOPS.items() if t.stop_reason & bit],
                      "link_errors": t.link_errors,
                      "telemetry_hz": round((len(stamps) - 1) / span, 1) if span > 0 else None,
                      "steps": t.steps, "images": t.images,
                      "prox_detections": t.prox_detections, "image_detections": t.image_detections,
                      "path_length_cm": round(t.path_length, 1)})
        if not self.camera:
            r["camera"] = "off (--no-camera)"
        elif v.camera_off:
            r["camera"] = f"off: {v.camera_off}"
        elif v.images > 0 and now - v.images_changed < CAMERA_IDLE_S:
            r["camera"] = "on"
        else:
            r["camera"] = "no frames yet" if v.images <= 0 else f"idle (no frame for {CAMERA_IDLE_S:g} s)"
        r["escapes"] = v.escapes
        if v.last_escape:
            r["last_escape"] = v.last_escape
        if v.dropped:
            r["dropped"] = v.dropped
        if v.pose is not None:
            r.update({"x_cm": round(v.pose.x, 1), "z_cm": round(v.pose.z, 1),
                      "heading_deg": round(math.degrees(v.pose.heading), 1),
                      "tracking_valid": v.pose.tracking_valid})
        if v.tracking is not None:
            r.update({"tracking": TRACKING.get(v.tracking.state, str(v.tracking.state)),
                      "tracking_rate_hz": round(v.tracking.rate_hz, 1),
                      "pose_age_s": round(v.tracking.age, 3)})
        return r


# --- Foxglove messages ---------------------------------------------------------------------
def _fg():
    from foxglove import messages
    return messages


def _time(t: float):
    m = _fg()
    t = max(t, 0.0)
    sec = int(math.floor(t))
    return m.Timestamp(sec, min(int(round((t - sec) * 1e9)), 999_999_999))


def _yaw(phi: float):
    return _fg().Quaternion(x=0.0, y=0.0, z=math.sin(phi / 2), w=math.cos(phi / 2))


def _pose(x_m: float, y_m: float, z_m: float = 0.0, phi: float = 0.0):
    m = _fg()
    return m.Pose(position=m.Vector3(x=x_m, y=y_m, z=z_m), orientation=_yaw(phi))


def _colour(rid: int, a: float = 1.0):
    r, g, b = PALETTE[(rid - 1) % len(PALETTE)]
    return _fg().Color(r=r, g=g, b=b, a=a)


def grid_planes(msg: bus.MapMsg) -> tuple[list[str], bytes]:
    """The map's planes interleaved per cell for foxglove.Grid: grid columns run along arena x
    and grid rows along arena z (the bus arrays are transposed), fields occupancy, explored and,
    when the map carries them, visits (uint8 each)."""
    occ = msg.occupancy
    explored = ((occ <= math.floor(FREE_BELOW * 254 - 1e-9)) | (occ >= math.ceil(OCCUPIED_ABOVE * 254 + 1e-9)))
    planes = [occ, explored.astype(np.uint8)]
    names = ["occupancy", "explored"]
    if msg.visits is not None:
        planes.append(msg.visits)
        names.append("visits")
    cells = np.stack([p.T for p in planes], axis=-1)    # (cols along z, rows along x, fields)
    return names, np.ascontiguousarray(cells).tobytes()


def grid_message(msg: bus.MapMsg):
    m = _fg()
    names, data = grid_planes(msg)
    u8 = m.PackedElementFieldNumericType.Uint8
    return m.Grid(timestamp=_time(msg.stamp), frame_id=FRAME,
                  pose=_pose(msg.origin_x / 100.0, msg.origin_z / 100.0),
                  column_count=msg.rows, cell_size=m.Vector2(x=msg.cell_size / 100.0, y=msg.cell_size / 100.0),
                  row_stride=msg.rows * len(names), cell_stride=len(names),
                  fields=[m.PackedElementField(name=n, offset=i, type=u8) for i, n in enumerate(names)],
                  data=data)


def robot_entity(rid: int, p, t: float):
    m = _fg()
    x, y = p.x / 100.0, p.z / 100.0
    colour = _colour(rid, 0.9) if p.tracking_valid else m.Color(r=0.6, g=0.6, b=0.6, a=0.6)
    return m.SceneEntity(
        timestamp=_time(t), frame_id=FRAME, id=f"robot_{rid}",
        metadata=[m.KeyValuePair(key="robot_id", value=str(rid)),
                  m.KeyValuePair(key="tracking_valid", value=str(p.tracking_valid).lower())],
        cylinders=[m.CylinderPrimitive(pose=_pose(x, y, 0.025, p.heading),
                                       size=m.Vector3(x=BODY_DIAMETER_M, y=BODY_DIAMETER_M, z=0.05),
                                       bottom_scale=1.0, top_scale=1.0, color=colour)],
        arrows=[m.ArrowPrimitive(pose=_pose(x, y, 0.055, p.heading), shaft_length=0.05, shaft_diameter=0.01,
                                 head_length=0.025, head_diameter=0.025, color=m.Color(r=0, g=0, b=0, a=1))],
        texts=[m.TextPrimitive(pose=_pose(x, y, 0.09), billboard=True, font_size=14, scale_invariant=True,
                               color=m.Color(r=0, g=0, b=0, a=1), text=str(rid))])


def trail_entity(rid: int, points: list, t: float):
    m = _fg()
    return m.SceneEntity(
        timestamp=_time(t), frame_id=FRAME, id=f"trail_{rid}",
        lines=[m.LinePrimitive(type=m.LinePrimitiveLineType.LineStrip, pose=_pose(0.0, 0.0, 0.002),
                               thickness=0.006, color=_colour(rid, 0.8),
                               points=[m.Point3(x=x / 100.0, y=z / 100.0, z=0.0) for x, z in points])])


def targets_entity(targets: list, t: float):
    m = _fg()
    size = m.Vector3(x=0.03, y=0.03, z=0.03)
    return m.SceneEntity(
        timestamp=_time(t), frame_id=FRAME, id="camera_targets",
        spheres=[m.SpherePrimitive(pose=_pose(x / 100.0, z / 100.0, 0.015), size=size, color=_colour(rid, 0.7))
                 for rid, x, z, _ in targets])


def event_log(e, t: float):
    m = _fg()
    level = {bus.EVENT_ABORT: m.LogLevel.Error, bus.EVENT_ROBOT_DROPPED: m.LogLevel.Warning,
             bus.EVENT_CAMERA_OFF: m.LogLevel.Warning}.get(e.event, m.LogLevel.Info)
    who = f"robot {e.robot_id}" if e.robot_id != bus.NO_ROBOT else "run"
    text = f"{who}: {EVENTS.get(e.event, e.event)} at mission {e.mission_time:.1f} s" + (f": {e.reason}" if e.reason else "")
    return m.Log(timestamp=_time(e.stamp), level=level, message=text, name=who)


STATUS_SCHEMA = {"type": "object", "title": "epuck_mas.Status", "properties": {
    "run": {"type": "string"}, "mission_time_s": {"type": ["number", "null"]},
    "explored_fraction": {"type": ["number", "null"]}, "coverage_count": {"type": ["integer", "null"]},
    "map_step": {"type": ["integer", "null"]}, "robots": {"type": "array", "items": {"type": "object"}},
    "components": {"type": "object"}, "viewer": {"type": "object"}}}
COVERAGE_SCHEMA = {"type": "object", "title": "epuck_mas.Coverage", "properties": {
    "explored_fraction": {"type": "number"}, "coverage_count": {"type": "integer"},
    "step": {"type": "integer"}, "seq": {"type": "integer"}, "stamp": {"type": "number"}}}


class Publisher:
    """The Foxglove side: one SDK context and WebSocket server, one channel per topic, and the
    thread that samples LiveState at fixed wall rates."""

    def __init__(self, state: LiveState, clock, host: str = "127.0.0.1", port: int = 8765):
        import foxglove
        from foxglove import channels as ch
        self.state, self.clock = state, clock
        self.ctx = foxglove.Context()
        self.server = foxglove.start_server(name="epuck-mas", host=host, port=port, context=self.ctx,
                                            message_backlog_size=128)
        self.port = self.server.port

        def json_channel(topic: str, schema: dict):
            return foxglove.Channel(topic, message_encoding="json", context=self.ctx,
                                    schema=foxglove.Schema(name=schema["title"], encoding="jsonschema",
                                                           data=json.dumps(schema).encode()))
        self.grid = ch.GridChannel("/map/occupancy", context=self.ctx)
        self.coverage = json_channel("/map/coverage", COVERAGE_SCHEMA)
        self.robots = ch.SceneUpdateChannel("/robots", context=self.ctx)
        self.trails = ch.SceneUpdateChannel("/robots/trails", context=self.ctx)
        self.detections = ch.SceneUpdateChannel("/detections", context=self.ctx)
        self.tf = ch.FrameTransformChannel("/tf", context=self.ctx)
        self.status = json_channel("/status", STATUS_SCHEMA)
        self.events = ch.LogChannel("/events", context=self.ctx)
        self.poses: dict[int, object] = {}
        self.errors = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="viewer-publish", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _pose_channel(self, rid: int):
        c = self.poses.get(rid)
        if c is None:
            from foxglove import channels as ch
            c = self.poses[rid] = ch.PoseInFrameChannel(f"/robots/{rid}/pose", context=self.ctx)
        return c

    def _loop(self) -> None:
        periods = {"robots": 1 / ROBOT_HZ, "map": 1 / MAP_HZ, "status": 1 / STATUS_HZ, "trails": 1 / TRAIL_HZ}
        due = {k: 0.0 for k in periods}
        seen_map = seen_targets = -1
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                for e in self.state.take_events():
                    self.events.log(event_log(e, e.stamp), log_time=_ns(e.stamp))
                if now >= due["robots"]:
                    due["robots"] = now + periods["robots"]
                    self.publish_robots()
                if now >= due["map"]:
                    due["map"] = now + periods["map"]
                    seen_map = self.publish_map(seen_map)
                if now >= due["status"]:
                    due["status"] = now + periods["status"]
                    t = self.clock.now()
                    self.status.log(self.state.status(t), log_time=_ns(t))
                if now >= due["trails"]:
                    due["trails"] = now + periods["trails"]
                    seen_targets = self.publish_trails(seen_targets)
            except Exception:  # noqa: BLE001 - keep publishing; the first three go to the log
                self.errors += 1
                if self.errors <= 3:
                    log.exception("viewer: publishing failed (%d so far)", self.errors)
            self._stop.wait(max(0.0, min(due.values()) - time.monotonic()))

    def publish_robots(self) -> None:
        poses = self.state.robot_poses()
        t = self.clock.now()
        ns = _ns(t)
        m = _fg()
        if self.robots.has_sinks():
            self.robots.log(m.SceneUpdate(entities=[robot_entity(r, p, p.stamp) for r, p in poses.items()]),
                            log_time=ns)
        for rid, p in poses.items():
            c = self._pose_channel(rid)
            if c.has_sinks():
                c.log(m.PoseInFrame(timestamp=_time(p.stamp), frame_id=FRAME,
                                    pose=_pose(p.x / 100.0, p.z / 100.0, 0.0, p.heading)), log_time=ns)
            if self.tf.has_sinks():
                self.tf.log(m.FrameTransform(timestamp=_time(p.stamp), parent_frame_id=FRAME,
                                             child_frame_id=f"robot_{rid}",
                                             translation=m.Vector3(x=p.x / 100.0, y=p.z / 100.0, z=0.0),
                                             rotation=_yaw(p.heading)), log_time=ns)

    def publish_map(self, seen: int) -> int:
        msg, version = self.state.latest_map()
        if msg is None or version == seen:
            return seen
        ns = _ns(msg.stamp)
        if self.grid.has_sinks():
            self.grid.log(grid_message(msg), log_time=ns)
        self.coverage.log({"explored_fraction": msg.explored_fraction, "coverage_count": msg.coverage_count,
                           "step": msg.step, "seq": msg.seq, "stamp": msg.stamp}, log_time=ns)
        return version

    def publish_trails(self, seen_targets: int) -> int:
        t = self.clock.now()
        ns = _ns(t)
        m = _fg()
        if self.trails.has_sinks():
            trails = self.state.trails()
            if trails:
                self.trails.log(m.SceneUpdate(entities=[trail_entity(r, pts, t) for r, pts in trails.items()]),
                                log_time=ns)
        targets, version = self.state.latest_targets()
        if self.detections.has_sinks():
            self.detections.log(m.SceneUpdate(entities=[targets_entity(targets, t)]), log_time=ns)
            seen_targets = version
        return seen_targets

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.server.stop()


def _ns(t: float) -> int:
    return int(max(t, 0.0) * 1e9)


# --- the process ---------------------------------------------------------------------------
LAYOUT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "view",
                      "epuck-mas-layout.json")


def write_layout(path: str, width_cm: float, length_cm: float) -> str:
    """The shipped layout with its top-down camera and 10 cm grid centred on an arena of this
    size (the shipped file is placed for the thesis arena, 120 x 240 cm)."""
    with open(LAYOUT, encoding="utf-8") as f:
        layout = json.load(f)
    cx, cy = width_cm / 200.0, length_cm / 200.0
    for key, panel in layout["configById"].items():
        if key.startswith("3D!"):
            panel["cameraState"]["targetOffset"] = [cx, cy, 0]
            panel["cameraState"]["distance"] = round(1.35 * max(width_cm, length_cm) / 100.0, 3)
            for layer in panel.get("layers", {}).values():
                if layer.get("layerId") == "foxglove.Grid":
                    layer["position"] = [cx, cy, layer["position"][2]]
                    layer["size"] = math.ceil(max(width_cm, length_cm) / 100.0 + 1)
                    layer["divisions"] = layer["size"] * 10
    with open(path, "w", encoding="utf-8") as f:
        json.dump(layout, f, indent=2)
    return path


def start(sup, args, run_dir: str, endpoint: str, robots: list[int], env: dict[str, str]) -> str:
    """Start the viewer as a component of the mission (`--view`), once the state server is up
    and before any robot moves, and say where to point Foxglove. Returns the WebSocket URL;
    raises ComponentError (with the viewer's own reason, e.g. the port in use)."""
    from .supervisor import Component
    if not 0 <= args.view_port <= 65535:
        raise ValueError(f"--view-port {args.view_port} is not a TCP port (0..65535)")
    argv = [sys.executable, "-u", "-m", "mas_cli.view", "--prefix", args.prefix,
            "--robots", ",".join(map(str, robots)), "--port", str(args.view_port)]
    zcfg = getattr(args, "zenoh_config", None)
    if zcfg:        # the secure bus: the viewer's own identity (epuck-mas certs makes viewer.json5)
        from . import secure
        argv += ["--zenoh-config", secure.config_for(zcfg, secure.VIEWER)]
    else:
        argv += ["--connect", endpoint]
    if getattr(args, "no_camera", False):
        argv.append("--no-camera")
    comp = Component("viewer", argv, os.path.join(run_dir, "logs", "viewer.log"),
                     {**env, "PYTHONPATH": os.pathsep.join(filter(None, [os.path.dirname(os.path.dirname(
                         os.path.abspath(__file__))), os.environ.get("PYTHONPATH", "")]))},
                     ready=r"viewer ready (ws://\S+)")
    layout = LAYOUT
    if not getattr(args, "lab_file", None):     # sim: a layout placed for this run's arena
        from .components import world_arena
        try:
            layout = write_layout(os.path.join(run_dir, "foxglove-layout.json"), *world_arena(args))
        except (OSError, ValueError, KeyError) as e:
            print(f"warning: no layout for this arena ({e}); the shipped one is placed for the thesis arena")
    m = sup.start(comp, ready_timeout=30)
    url = m.group(1)
    print(f"live view: open {url} in Foxglove (Open connection > Foxglove WebSocket); "
          f"layout {layout}", flush=True)
    threading.Thread(target=_watch, args=(comp,), name="viewer-watch", daemon=True).start()
    return url


def _watch(comp) -> None:
    """Say so when the viewer exits on its own: the mission goes on without its view."""
    rc = comp.proc.wait()
    if not comp.stopping:
        print(f"\nwarning: the live view stopped (exit status {rc}); the mission goes on; "
              f"log {comp.log_path}", flush=True)


def subscribe(session, state: LiveState) -> list:
    """Declare the bus subscribers; each callback only hands the payload to LiveState."""
    p = state.prefix

    def cb(sample) -> None:
        state.on_sample(str(sample.key_expr), sample.payload.to_bytes())
    keys = [f"{p}/pose/*", f"{p}/map", f"{p}/obs/*", f"{p}/telemetry/*", f"{p}/heartbeat/**",
            f"{p}/event", bus.key_event_agent(p, "*"), f"{p}/tracking/*"]
    return [session.declare_subscriber(k, cb) for k in keys]


def fetch_current_map(session, state: LiveState, timeout: float = 2.0) -> None:
    """A late joiner asks the state server for its map (protocol/bus.md, map request)."""
    try:
        for reply in session.get(bus.key_map_current(state.prefix), timeout=timeout):
            ok = getattr(reply, "ok", None)
            if ok is not None:
                state.on_sample(bus.key_map(state.prefix), ok.payload.to_bytes())
    except Exception as e:  # noqa: BLE001 - no server yet: the published maps will come
        log.info("no current map from the state server (%s)", e)


def _robot_list(text: str) -> list[int]:
    try:
        ids = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"robot ids must be integers separated by commas, not {text!r}") from None
    if not ids or any(not 0 <= r < bus.NO_ROBOT for r in ids):
        raise argparse.ArgumentTypeError(f"robot ids must be 0..65534: {text!r}")
    return ids


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m mas_cli.view", description=(
        "Live view of a mission: subscribe to the bus and serve the map, robots, detections and "
        "status to Foxglove over its WebSocket protocol."))
    p.add_argument("--connect", default=None, help="Zenoh endpoint of the state server (default tcp/127.0.0.1:7447)")
    p.add_argument("--zenoh-config", default=None, help="Zenoh JSON5 config file instead of --connect")
    p.add_argument("--prefix", default="mas", help="bus key prefix (default mas)")
    p.add_argument("--robots", type=_robot_list, default=None, help="robot ids, e.g. 1,2,3 (others are rejected)")
    p.add_argument("--port", type=int, default=8765, help="WebSocket port (default 8765; 0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--no-camera", action="store_true", help="the agents run without cameras (status says so)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s viewer %(levelname)s %(message)s")
    if not 0 <= args.port <= 65535:
        print(f"viewer: --port {args.port} is not a TCP port (0..65535)", file=sys.stderr)
        return 2
    from mas_protocol import zsession
    from mas_protocol.clock import MissionClock
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))     # no lock in a handler
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    state = LiveState(args.prefix, args.robots, camera=not args.no_camera)
    try:
        pub = Publisher(state, MissionClock(), args.host, args.port)
    except (RuntimeError, OSError) as e:
        msg = str(e)
        hint = "; choose another port with --view-port" if "in use" in msg else ""
        print(f"viewer: cannot serve on {args.host}:{args.port}: {msg}{hint}", file=sys.stderr)
        return 1
    try:
        session = zsession.open_client(args.connect or zsession.DEFAULT_ENDPOINT, args.zenoh_config)
    except Exception as e:  # noqa: BLE001 - zenoh raises its own error type
        print(f"viewer: cannot open the bus session: {e}", file=sys.stderr)
        pub.server.stop()
        return 1
    subs = subscribe(session, state)
    fetch_current_map(session, state)
    pub.start()
    print(f"viewer ready ws://localhost:{pub.port}", flush=True)
    try:
        while not stop:
            time.sleep(0.2)
    finally:
        pub.stop()
        for s in subs:
            s.undeclare()
        session.close()
        counts = state.rejects.snapshot()
        print(f"viewer stopped; received {state.received}; rejected {counts or 'none'}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
