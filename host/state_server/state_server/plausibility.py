"""Physically impossible input, rejected before it reaches the map: a pose that jumped further
than the robot can drive, and an observation entry further from the observing robot than its
sensor reaches. Times are mission seconds (already scaled by the time scale, so a speed bound in
cm per mission second holds at any scale). No I/O; the service holds its lock around calls.

Bounds (server.* in the configuration):
- speed: the e-puck's wheels top out at 1000 steps/s x 0.01288 cm/step = 12.9 cm/s
  (protocol/frames.md), so `max_speed_cm_s` = 13.
- camera: a target is reported only for a blob wider than 10 px; the range polynomial of
  ../shared/design/ALGORITHMS.md (Appendix C) gives at most 110 cm there, plus 6 cm of radii and
  at most ~24 cm of lateral offset: 119 cm from the robot's centre, so `camera_range_cm` = 120.
- proximity: the IR sensors reach about 8 cm from the centre (ALGORITHMS.md), so
  `proximity_range_cm` = 12.
- `pose_slack_cm` (10) absorbs mocap noise, cell rounding and the agent's pose being a few
  samples older than the server's.
A pose is judged against the last accepted one: allowed = max_speed * dt + slack. So that one
forged (or mis-tracked) pose cannot lock the real robot out, POSE_RESYNC_AFTER consecutive
rejected poses that are plausible among themselves re-anchor the robot there (counted). An
entry is judged against the robot's accepted pose nearest its stamp (the stamp clamped to the
last HISTORY_S): allowed = sensor range + max_speed * |dt| + slack, where a stamp after the
newest accepted pose counts at most `stale_drive_s` (1 s) past it: a robot without fresh poses
is stopped by its agent host (a forged camera target 170 cm off was taken after a 6 s dropout,
when the bound had grown to 208 cm). A robot with no pose yet is not judged (nothing to judge by).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .config import ServerConfig
from .update import SENSOR_CAMERA, SENSOR_FREE, SENSOR_PROX

POSE_RESYNC_AFTER = 5     # consecutive mutually plausible rejected poses that re-anchor a robot
HISTORY_S = 2.0           # mission s of accepted poses kept per robot (a stamp older than this
                          # widens an entry's bound by at most max_speed * HISTORY_S = 26 cm)
HISTORY_PERIOD_S = 0.05   # one history sample per this many mission s at most


@dataclass
class _Track:
    x: float
    z: float
    t: float
    history: deque
    cand: tuple[float, float, float] | None = None
    chain: int = 0


class Plausibility:
    def __init__(self, cfg: ServerConfig):
        self.cfg = cfg
        self._tracks: dict[int, _Track] = {}
        self.pose_resyncs = 0

    def _reach(self, dt: float) -> float:
        return self.cfg.max_speed_cm_s * abs(dt) + self.cfg.pose_slack_cm

    def pose(self, robot_id: int, x: float, z: float, now: float) -> str | None:
        """A valid (tracked) pose received at mission time `now`: None to accept it, or the
        reject reason. Accepted poses become the reference for the next ones and entries."""
        if not self.cfg.check_plausibility:
            return None
        t = self._tracks.get(robot_id)
        if t is None:
            t = self._tracks[robot_id] = _Track(x, z, now, deque([(now, x, z)]))
            return None
        if math.hypot(x - t.x, z - t.z) <= self._reach(now - t.t):
            self._accept(t, x, z, now)
            return None
        c = t.cand
        if c is not None and math.hypot(x - c[0], z - c[1]) <= self._reach(now - c[2]):
            t.chain += 1
        else:
            t.chain = 1
        t.cand = (x, z, now)
        if t.chain >= POSE_RESYNC_AFTER:
            self.pose_resyncs += 1
            t.history.clear()
            self._accept(t, x, z, now)
            return None
        return "implausible_pose"

    def _accept(self, t: _Track, x: float, z: float, now: float) -> None:
        t.x, t.z, t.t, t.cand, t.chain = x, z, now, None, 0
        h = t.history
        if not h or now - h[-1][0] >= HISTORY_PERIOD_S:
            h.append((now, x, z))
        else:
            h[-1] = (now, x, z)
        while h and now - h[0][0] > HISTORY_S:
            h.popleft()

    def entry(self, robot_id: int, sensor: int, x: float, z: float, stamp: float,
              now: float) -> str | None:
        """An observation entry (arena cm) stamped `stamp`: None if the observing robot could
        have sensed it, else the reject reason."""
        if not self.cfg.check_plausibility:
            return None
        t = self._tracks.get(robot_id)
        if t is None or not t.history:
            return None
        when = min(max(stamp, now - HISTORY_S), now) if math.isfinite(stamp) else now
        ts, px, pz = min(t.history, key=lambda s: abs(s[0] - when))
        if when > t.t:      # after the newest accepted pose: the robot may have moved since,
            # but not for long: an agent host stops its robot once its pose is older than its
            # bound (safety.max_pose_age_s, 0.3 s, plus the speed lease's transit), so a pose
            # stream that stopped (a dropout, a dead bridge) does not widen the bound for ever.
            ts, px, pz = t.t, t.x, t.z
            when = min(when, t.t + self.cfg.stale_drive_s)
        rng = {SENSOR_PROX: self.cfg.proximity_range_cm, SENSOR_CAMERA: self.cfg.camera_range_cm,
               SENSOR_FREE: self.cfg.camera_range_cm}.get(sensor)
        if rng is None:
            return None      # the engine rejects unknown sensors itself
        if math.hypot(x - px, z - pz) <= rng + self._reach(when - ts):
            return None
        return "implausible_range"
