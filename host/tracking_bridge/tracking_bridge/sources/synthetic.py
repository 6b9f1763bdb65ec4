"""sim://NAME[,NAME...][?rate=100&radius=0.3&speed=0.2]: a synthetic Motive-like stream (Y-up,
metres) with no server at all, for bringing up consumers of the bus: each body drives a circle
of `radius` m around the mocap origin at `speed` m/s, facing along its path."""
from __future__ import annotations

import math
import time

from .base import RawPose, Source


class SyntheticSource(Source):
    """Bodies `names` at `rate` Hz (> 0); body k starts 2*pi*k/n around the circle."""

    def __init__(self, url: str, rejects, names: list[str], rate: float = 100.0,
                 radius: float = 0.3, speed: float = 0.2):
        super().__init__(url, rejects)
        for label, v in (("rate", rate), ("radius", radius)):
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"sim {label} must be > 0, got {v}")
        if not math.isfinite(speed):
            raise ValueError(f"sim speed must be finite, got {speed}")
        self.names = names or ["sim 1"]
        self.rate, self.radius, self.speed = rate, radius, speed

    def pose_at(self, k: int, t: float) -> tuple[tuple, tuple]:
        """Position and orientation of body k at t s: counter-clockwise seen from above (+y),
        so the heading about +y is the angle on the circle plus pi/2."""
        a = 2 * math.pi * k / len(self.names) + self.speed / self.radius * t
        # floor pair (a, b) = (x, -z): a circle in (x, -z) is counter-clockwise from above
        pos = (self.radius * math.cos(a), 0.02, -self.radius * math.sin(a))
        psi = a + math.pi / 2
        return pos, (0.0, math.sin(psi / 2), 0.0, math.cos(psi / 2))

    def run(self) -> None:
        self.connects += 1
        self.connected.set()
        start = time.monotonic()
        tick = 0
        while not self._stop.is_set():
            due = start + tick / self.rate
            if self._stop.wait(max(0.0, due - time.monotonic())):
                return
            now = time.monotonic()
            frame = []
            for k, name in enumerate(self.names):
                pos, quat = self.pose_at(k, due - start)
                frame.append(RawPose(name, None, pos, quat, True, due - start, now))
            self._sink(frame)
            tick += 1
