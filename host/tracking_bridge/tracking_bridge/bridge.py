"""The bridge itself: samples from the sources are gated (untracked, NaN, all-zero, degenerate
poses dropped and counted), mapped to robots, transformed into the arena frame and published
as bus.Pose at the source rate; a status thread publishes bus.TrackingStatus per body and the
bridge's heartbeat."""
from __future__ import annotations

import collections
import logging
import math
import threading
import time

from mas_protocol import bus
from mas_protocol.clock import MissionClock
from mas_protocol.rejects import RejectCounter

from .config import BridgeConfig
from .publisher import BusPublisher
from .sources import RawPose, open_sources
from .sources.replay import Recorder
from .status import BodyHealth
from .transform import DegeneratePose

log = logging.getLogger("tracking_bridge")
IDENTITY = (0.0, 0.0, 0.0, 1.0)
_finite = math.isfinite


def gate(p: RawPose) -> str | None:
    """Why a sample cannot be a pose measurement, or None."""
    if not p.valid:
        return "untracked"
    x, y, z = p.pos
    qx, qy, qz, qw = p.quat
    if not (_finite(x) and _finite(y) and _finite(z) and _finite(qx) and _finite(qy)
            and _finite(qz) and _finite(qw)):
        return "non_finite"
    if p.pos == (0.0, 0.0, 0.0) and (p.quat == IDENTITY or not any(p.quat)):
        return "all_zero"  # Motive's "Zero When Untracked" (and unset trackers)
    return None


class Bridge:
    """Runs the sources and publishes. Thread-safety: on_poses is called from every source
    thread; per-robot state is kept under one lock, the Zenoh puts happen outside it."""

    def __init__(self, cfg: BridgeConfig, session, clock: MissionClock | None = None,
                 keep_latency: int = 200_000):
        self.cfg = cfg
        self.transform = cfg.transform()
        self.bodies = cfg.body_map()
        self.clock = clock or MissionClock()
        self.rejects = RejectCounter(logging.getLogger("tracking_bridge.rejects"))
        self.sources = open_sources(cfg.sources, self.rejects)
        self.publisher = BusPublisher(session, cfg.prefix, self.bodies.robots())
        self.recorder = Recorder(cfg.record) if cfg.record else None
        now = time.monotonic()
        self.health = {r: BodyHealth(r, self.bodies.label(r), cfg.stale_after_s, cfg.rate_min_hz,
                                     cfg.rate_max_hz, now) for r in self.bodies.robots()}
        self.published = 0
        self.latency: collections.deque = collections.deque(maxlen=keep_latency)  # s, recv->put
        self.first_pose = threading.Event()
        self._last: dict[int, tuple[float, float, float]] = {}  # last valid x cm, z cm, heading
        self._last_source: dict[int, float] = {}
        self._seq = collections.Counter()
        # This bridge's incarnation in every header (protocol/bus.md): a restarted bridge
        # starts its seqs at 0 again under a new epoch, and receivers take it as new.
        self.epoch = bus.new_epoch()
        self._unmapped: set = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._status_thread: threading.Thread | None = None
        self._t0 = now
        # MissionClock is anchored on the monotonic clock: one affine map turns a receive time
        # into mission time without a clock call per sample.
        self._mission0, self._mono0 = self.clock.now(), time.monotonic()

    # ---- lifecycle -------------------------------------------------------------------------
    def start(self) -> "Bridge":
        for s in self.sources:
            s.start(self.on_poses)
        self._status_thread = threading.Thread(target=self._status_loop, name="tracking-status",
                                               daemon=True)
        self._status_thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        for s in self.sources:
            s.stop()
        if self._status_thread:
            self._status_thread.join(timeout=2.0)
        self.publisher.close()
        if self.recorder:
            self.recorder.close()

    # ---- samples ---------------------------------------------------------------------------
    def on_poses(self, batch: list[RawPose]) -> None:
        """One read of a source: gate, map and transform every sample, update the robots'
        state under one lock, then hand the whole frame to Zenoh back to back (interleaving
        Python work with puts keeps waking Zenoh's sender per pose, which costs latency)."""
        if self.recorder:
            for p in batch:
                self.recorder.write(p)
        resolve, apply = self.bodies.resolve, self.transform.apply
        work = []
        for p in batch:
            robot = resolve(p.name, p.body_id)
            if robot is None:
                self._unmapped_body(p)
                continue
            reason = gate(p)
            pose = None
            if reason is None:
                try:
                    pose = apply(p.pos, p.quat)
                except DegeneratePose:
                    reason = "degenerate"
            work.append((robot, p, pose, reason))
        out, rejected = [], []
        with self._lock:
            for robot, p, pose, reason in work:
                h = self.health[robot]
                if reason is None:
                    h.on_valid(p.recv_time)
                    self._last[robot] = pose
                    self._last_source[robot] = p.source_time
                else:
                    h.on_rejected(p.recv_time, untracked=reason == "untracked")
                    pose = self._last.get(robot)
                    rejected.append((reason, robot, pose is None))
                    if pose is None:
                        continue
                seq = self._seq[robot]
                self._seq[robot] = (seq + 1) & 0xFFFFFFFF
                out.append((robot, seq, p.source_time, p.recv_time, pose, reason is None))
        for reason, robot, first in rejected:
            self.rejects.reject(reason, f"robot {robot}, before any valid pose" if first
                                else f"robot {robot}")
        self._publish(out)

    def _unmapped_body(self, p: RawPose) -> None:
        key = p.name if p.name is not None else p.body_id
        if key not in self._unmapped:
            self._unmapped.add(key)
            log.info("rigid body %r is not mapped to a robot; ignored", key)

    def _publish(self, items: list) -> None:
        """items: (robot, seq, source time, receive time, (x, z, heading), valid). Encodes all,
        then puts all; the latency of each is taken when its put returned."""
        m0, mono0, scale = self._mission0, self._mono0, self.clock.scale
        ready = []
        for robot, seq, source_time, recv_time, (x, z, heading), valid in items:
            stamp = m0 + (recv_time - mono0) * scale
            try:
                ready.append((robot, bus.encode_pose(robot, seq, source_time, stamp, x, z, heading,
                                                     valid, self.epoch), recv_time))
            except bus.EncodeError as e:
                self.rejects.reject("unencodable", f"robot {robot}: {e}")
        put, mono, lat = self.publisher.pose, time.monotonic, self.latency.append
        for robot, payload, recv_time in ready:
            put(robot, payload)
            lat(mono() - recv_time)
        if ready:
            with self._lock:
                self.published += len(ready)
            if not self.first_pose.is_set():
                self.first_pose.set()

    # ---- status ----------------------------------------------------------------------------
    def _status_loop(self) -> None:
        period = 1.0 / self.cfg.publish_hz
        seq = 0
        next_beat = 0.0
        while not self._stop.wait(period):
            now = time.monotonic()
            stamp = self.clock.now()
            for robot, h in self.health.items():
                with self._lock:
                    msg = h.status(seq, stamp, now)
                    msg.epoch = self.epoch
                    last = self._last.get(robot)
                    pseq = self._seq[robot]
                    if msg.state == bus.TRACK_STALE and last is not None:
                        self._seq[robot] = (pseq + 1) & 0xFFFFFFFF
                try:
                    self.publisher.status(robot, msg.encode())
                except bus.EncodeError as e:
                    self.rejects.reject("unencodable", f"status of robot {robot}: {e}")
                if msg.state == bus.TRACK_STALE and last is not None:
                    # agents learn the body is lost even when the source went silent
                    self._publish([(robot, pseq, self._last_source[robot], now, last, False)])
            seq = (seq + 1) & 0xFFFFFFFF
            if now >= next_beat:
                next_beat = now + 1.0
                self._heartbeat(seq, stamp, now)

    def _heartbeat(self, seq: int, stamp: float, now: float) -> None:
        if not any(s.connected.is_set() for s in self.sources):
            state = bus.STATE_STARTING if self.published == 0 else bus.STATE_DEGRADED
        elif all(s.connected.is_set() for s in self.sources):
            state = bus.STATE_RUNNING
        else:
            state = bus.STATE_DEGRADED
        uptime = int((now - self._t0) * 1000) & 0xFFFFFFFF
        self.publisher.heartbeat(bus.Heartbeat(bus.NO_ROBOT, seq, stamp, bus.ROLE_BRIDGE, state,
                                               uptime, self.epoch).encode())

    # ---- figures ---------------------------------------------------------------------------
    def stats(self) -> dict:
        return {"published": self.published, "rejected": self.rejects.snapshot(),
                "sources": {s.url: {"connected": s.connected.is_set(), "connects": s.connects}
                            for s in self.sources}}
