"""Differential-drive kinematics from executed motor steps, with the thesis's systematic
odometry error (eq. 2-7, 2-8) and a per-robot wheel mismatch. Frame as protocol/frames.md."""
from __future__ import annotations

import math
import random
from dataclasses import dataclass

from ..world import model as m

STEPS_PER_REV = 1000
WHEEL_DIAMETER = 4.1     # cm
AXLE = 5.3               # cm
CM_PER_STEP = math.pi * WHEEL_DIAMETER / STEPS_PER_REV   # 0.01288 cm


@dataclass
class Body:
    """Pose of one robot: x, z in cm (arena frame), phi in rad (wrapped to [-pi, pi))."""
    x: float
    z: float
    phi: float


class Drive:
    """Turns wheel step increments into body motion. dR, dL scale the distance each wheel
    covers per step, dB the effective axle (1.0 = ideal)."""

    def __init__(self, odo: m.Odometry, rng: random.Random):
        self.dR, self.dL, self.dB = odo.dR, odo.dL, odo.dB
        if odo.wheel_mismatch > 0:
            self.dR *= 1.0 + rng.gauss(0.0, odo.wheel_mismatch)
            self.dL *= 1.0 + rng.gauss(0.0, odo.wheel_mismatch)

    def advance(self, body: Body, steps_left: float, steps_right: float) -> None:
        """Move `body` by the given wheel steps (signed), integrating along the arc midpoint."""
        if steps_left == 0 and steps_right == 0:
            return
        sl = steps_left * CM_PER_STEP * self.dL
        sr = steps_right * CM_PER_STEP * self.dR
        ds = (sr + sl) / 2
        dphi = (sr - sl) / (self.dB * AXLE)
        mid = body.phi + dphi / 2
        body.x += ds * math.cos(mid)
        body.z += ds * math.sin(mid)
        body.phi = (body.phi + dphi + math.pi) % (2 * math.pi) - math.pi
