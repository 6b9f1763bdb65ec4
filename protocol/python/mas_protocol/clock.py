"""The mission clock shared by every host process (protocol/bus.md, "Clock").

In the lab the mission clock is the wall clock. In simulation every process runs the same
affine clock, mission = origin + (wall - origin) * scale, so a time-scaled run stays consistent
across processes. Scale and origin come from MAS_TIME_SCALE / MAS_TIME_ORIGIN or arguments.
"""
from __future__ import annotations

import os
import time


class MissionClock:
    """Mission time in seconds. Invariant: scale > 0; now() is monotone non-decreasing."""

    def __init__(self, scale: float | None = None, origin: float | None = None):
        if scale is None:
            scale = float(os.environ.get("MAS_TIME_SCALE", "1") or 1)
        if origin is None:
            env = os.environ.get("MAS_TIME_ORIGIN")
            origin = float(env) if env else time.time()
        if not (scale > 0):
            raise ValueError(f"time scale must be > 0, got {scale}")
        self.scale = float(scale)
        self.origin = float(origin)
        # Anchor on the monotonic clock so wall-clock steps do not move mission time.
        self._wall0 = time.time()
        self._mono0 = time.monotonic()

    def wall(self) -> float:
        return self._wall0 + (time.monotonic() - self._mono0)

    def now(self) -> float:
        """Current mission time (s)."""
        return self.origin + (self.wall() - self.origin) * self.scale

    def to_wall_interval(self, mission_seconds: float) -> float:
        """Wall seconds that correspond to a mission interval."""
        return mission_seconds / self.scale

    def sleep(self, mission_seconds: float) -> None:
        if mission_seconds > 0:
            time.sleep(mission_seconds / self.scale)

    def env(self) -> dict[str, str]:
        """Environment for child processes so they share this clock."""
        return {"MAS_TIME_SCALE": repr(self.scale), "MAS_TIME_ORIGIN": repr(self.origin)}
