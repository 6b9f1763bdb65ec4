"""The e-puck's 8 IR proximity sensors: ray casting from the body edge at the frames.md headings,
the reference's calibration table (distance -> reflected ADC counts), noise and ambient light.
Output is what the host port's epuck_host_set_ir takes: (ambient ADC, reflected amount), 12-bit."""
from __future__ import annotations

import math

import numpy as np

from ..world import model as m
from .scene import Scene

# Body-frame headings (rad, + = left), protocol/frames.md; sensors on a 3.5 cm radius.
HEADINGS = np.radians([-17.0, -46.0, -90.0, -151.0, 151.0, 90.0, 46.0, 17.0])
SENSOR_RADIUS = 3.5
# Webots calibration of the real e-puck (reference section 2): distance cm -> value.
TABLE_D = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
TABLE_V = np.array([4095, 2133, 1466, 601, 384, 235, 158, 120, 104, 67], float)


def response(d: np.ndarray, fade_to: float) -> np.ndarray:
    """Reflected amount for a facing surface at distance d cm: the table, then a linear fade from
    its 7 cm value to 0 at `fade_to` (the table stops at 7 cm; the sensor is blind by ~10 cm)."""
    d = np.asarray(d, float)
    v = np.interp(d, TABLE_D, TABLE_V)
    fade = TABLE_V[-1] * np.clip((fade_to - d) / (fade_to - TABLE_D[-1]), 0.0, 1.0)
    return np.where(d <= TABLE_D[-1], v, fade)


class IrSensors:
    """IR model for one world. read() is pure apart from the random generator it is given."""

    def __init__(self, world: m.World, scene: Scene):
        self.p = world.ir
        self.scene = scene
        n = self.p.rays
        half = self.p.aperture / 2
        self.offsets = np.linspace(-half, half, n) if n > 1 else np.zeros(1)
        rel = self.offsets / half if half > 0 and n > 1 else np.zeros(n)
        self.weights = 1.0 - 0.3 * rel ** 2          # the cone is brightest on its axis
        self.ray_heading = (HEADINGS[:, None] + self.offsets[None, :]).ravel()
        self.ray_weight = np.tile(self.weights, 8)
        self._free: dict[int, tuple[float, float, float]] = {}   # key -> x, z, solid-free radius

    def distances(self, x: float, z: float, phi: float, others: list[tuple[float, float]],
                  radius: float = 3.5, key=None) -> tuple[np.ndarray, np.ndarray]:
        """Per-ray distance (cm, from the sensor) to the nearest solid and that solid's IR gain.
        Only solids within reach are cast against: the common open-floor case costs almost nothing."""
        reach = SENSOR_RADIUS + self.p.fade_to + 0.5
        others = [o for o in others if math.hypot(o[0] - x, o[1] - z) < reach + radius]
        nray = 8 * len(self.offsets)
        f = self._free.get(key) if key is not None else None
        if f and math.hypot(x - f[0], z - f[1]) < f[2] - reach:
            bi = ci = np.zeros(0, int)        # still inside a disc known to hold no solid
        else:
            bi, ci = self.scene.near(x, z, reach)
            if key is not None:
                self._free[key] = (x, z, self.scene.clearance(x, z))
        if len(bi) == 0 and len(ci) == 0 and not others:
            return np.full(nray, np.inf), np.zeros(nray)
        sx = x + SENSOR_RADIUS * np.cos(phi + HEADINGS)
        sz = z + SENSOR_RADIUS * np.sin(phi + HEADINGS)
        n = len(self.offsets)
        ox, oz = np.repeat(sx, n), np.repeat(sz, n)
        ang = phi + self.ray_heading
        rx = [o[0] for o in others]
        rz = [o[1] for o in others]
        t, _ = self.scene.cast(ox, oz, np.cos(ang), np.sin(ang), rx, rz, [radius] * len(others), bi, ci)
        k = np.argmin(t, axis=1)
        d = t[np.arange(len(t)), k]
        refl = self.scene.reflect
        gains = np.concatenate([refl[bi], refl[self.scene.n_boxes + ci], np.full(len(others), 0.7)])
        gain = gains[k]
        return d, gain

    def read(self, x: float, z: float, phi: float, others: list[tuple[float, float]],
             rng: np.random.Generator, key=None) -> list[tuple[int, int]]:
        """(ambient, reflected) per sensor 0..7, integers 0..4095. `key` (e.g. the robot id)
        lets the model remember free space around a robot between calls."""
        d, gain = self.distances(x, z, phi, others, key=key)
        if not np.isfinite(d).any():
            ambient = self.p.ambient + self.p.ambient_noise * rng.standard_normal(8)
            amb = np.clip(np.rint(ambient), 0, 4095).astype(int).tolist()
            return [(a, 0) for a in amb]
        per_ray = response(np.minimum(d, 1e6), self.p.fade_to) * gain * self.ray_weight
        per_ray = per_ray.reshape(8, -1)
        best = np.argmax(per_ray, axis=1)
        value = per_ray[np.arange(8), best]
        dist = d.reshape(8, -1)[np.arange(8), best]
        rel = self.p.noise_near + (self.p.noise - self.p.noise_near) * np.clip(dist / TABLE_D[-1], 0, 1)
        value = value * (1.0 + rel * rng.standard_normal(8))
        ambient = self.p.ambient + self.p.ambient_noise * rng.standard_normal(8)
        amb = np.clip(np.rint(ambient), 0, 4095).astype(int)
        refl = np.clip(np.rint(value), 0, 4095).astype(int)
        return list(zip(amb.tolist(), refl.tolist()))
