"""Per-body tracking health: rate over the last second, age of the last valid pose, stale and
rate-band detection, counts of dropped poses; the source of bus.TrackingStatus."""
from __future__ import annotations

import collections
import logging

from mas_protocol import bus

log = logging.getLogger("tracking_bridge.status")


class BodyHealth:
    """Health of one body on the monotonic clock (s). Thread-safety: called under the bridge's
    lock. stale_after s > 0; rate band [rate_min, rate_max] Hz, None = unchecked."""

    def __init__(self, robot: int, label: str, stale_after: float, rate_min, rate_max,
                 created: float):
        self.robot, self.label = robot, label
        self.created = created  # a body never seen reports its age since the bridge started
        self.stale_after, self.rate_min, self.rate_max = stale_after, rate_min, rate_max
        self.valid_times: collections.deque = collections.deque()
        self.last_valid: float | None = None
        self.last_seen: float | None = None
        self.last_untracked = False
        self.rejected = 0
        self.valid = 0
        self._warned: int | None = None

    def on_valid(self, now: float) -> None:
        self.valid_times.append(now)
        self.last_valid = self.last_seen = now
        self.last_untracked = False
        self.valid += 1

    def on_rejected(self, now: float, untracked: bool) -> None:
        self.rejected += 1
        self.last_seen = now
        self.last_untracked = untracked

    def rate(self, now: float) -> float:
        while self.valid_times and now - self.valid_times[0] > 1.0:
            self.valid_times.popleft()
        return float(len(self.valid_times))

    def age(self, now: float) -> float:
        return now - (self.last_valid if self.last_valid is not None else self.created)

    def state(self, now: float) -> int:
        if self.last_seen is None:
            return bus.TRACK_NEVER_SEEN
        if self.last_untracked and now - self.last_seen <= self.stale_after:
            return bus.TRACK_UNTRACKED
        if self.age(now) > self.stale_after:
            return bus.TRACK_STALE
        r = self.rate(now)
        # The first second after (re)acquisition has not filled the window yet.
        filled = self.valid_times and now - self.valid_times[0] >= 0.9
        if filled and ((self.rate_min is not None and r < self.rate_min)
                       or (self.rate_max is not None and r > self.rate_max)):
            return bus.TRACK_RATE
        return bus.TRACK_OK

    def status(self, seq: int, stamp: float, now: float) -> bus.TrackingStatus:
        st = self.state(now)
        if st != self._warned:
            self._log_transition(st, now)
            self._warned = st
        return bus.TrackingStatus(self.robot, seq, stamp, self.rate(now), self.age(now), st,
                                  self.rejected)

    def _log_transition(self, st: int, now: float) -> None:
        who = f"robot {self.robot} ({self.label})"
        if st == bus.TRACK_RATE:
            log.warning("%s: pose rate %.1f Hz outside the band [%s, %s] Hz", who, self.rate(now),
                        self.rate_min, self.rate_max)
        elif st == bus.TRACK_STALE:
            log.warning("%s: stale, no valid pose for %.2f s", who, self.age(now))
        elif st == bus.TRACK_UNTRACKED:
            log.warning("%s: the mocap system reports it untracked", who)
        elif st == bus.TRACK_OK and self._warned is not None:
            log.info("%s: tracking ok (%.0f Hz)", who, self.rate(now))
