"""Renders what an e-puck's camera sees for the current J window, as wire bytes.

Pinhole model of the 640x480 sensor: focal length f = 320 / tan(hfov / 2) px with hfov = 56 deg
for the full sensor width (PO3030/PO6030 class lens), so the default zoom-8 40x40 window (a
320x240 px region, subsampled 8x) spans about 30 deg horizontally. Camera at the front of the
body, `height` cm above the floor, looking along the heading (body angle 0), no tilt.
Each output column is one 2-D ray cast against all solids; rows then pick the first solid whose
height range contains the ray's height at that distance, else the floor, else the background.
"""
from __future__ import annotations

import math

import numpy as np

from ..world import model as m
from .scene import Scene

SENSOR_W, SENSOR_H = 640, 480
LENS_OFFSET = 3.4    # cm ahead of the robot centre


def to_wire(rgb: np.ndarray, mode: int) -> bytes:
    """rgb: uint8 [h, w, 3] -> grey (mode 0, 1 byte/px) or RGB565 big-endian (2 bytes/px)."""
    if mode == 0:
        grey = rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114
        return np.clip(np.rint(grey), 0, 255).astype(np.uint8).tobytes()
    r = rgb[..., 0].astype(np.uint16) >> 3
    g = rgb[..., 1].astype(np.uint16) >> 2
    b = rgb[..., 2].astype(np.uint16) >> 3
    return ((r << 11) | (g << 5) | b).astype(">u2").tobytes()


class Camera:
    def __init__(self, world: m.World, scene: Scene):
        self.w = world
        self.p = world.camera
        self.scene = scene
        self.f = (SENSOR_W / 2) / math.tan(self.p.hfov / 2)

    def render(self, x: float, z: float, phi: float, others: list[tuple[float, float, tuple]],
               width: int, height: int, zoom: int, x0: int, y0: int,
               rng: np.random.Generator | None = None) -> np.ndarray:
        """uint8 [height, width, 3] image. others: (x, z, colour) of the other robots."""
        zoom = max(1, int(zoom))
        if x0 < 0:
            x0 = (SENSOR_W - width * zoom) // 2
        if y0 < 0:
            y0 = (SENSOR_H - height * zoom) // 2
        u = x0 + (np.arange(width) + 0.5) * zoom
        v = y0 + (np.arange(height) + 0.5) * zoom
        du = (u - SENSOR_W / 2) / self.f           # + = image right = robot's right
        dv = (v - SENSOR_H / 2) / self.f           # + = image down
        ang = phi - np.arctan(du)
        L = np.sqrt(1.0 + du * du)                 # horizontal length per unit forward
        dirx, dirz = np.cos(ang), np.sin(ang)
        ox = x + LENS_OFFSET * math.cos(phi)
        oz = z + LENS_OFFSET * math.sin(phi)
        rr = self.p.robot_height
        rx = [o[0] for o in others]
        rz = [o[1] for o in others]
        t, ndot = self.scene.cast(np.full(width, ox), np.full(width, oz), dirx, dirz,
                                  rx, rz, [3.5] * len(others))
        H = np.concatenate([self.scene.height, np.full(len(others), rr)])
        colours = np.concatenate([self.scene.colour, np.array([o[2] for o in others], float).reshape(-1, 3)])
        s = t / L[:, None]                          # forward-axis distance per (column, prim)
        hgt = self.p.height - dv[:, None, None] * s[None, :, :]
        valid = (hgt >= 0.0) & (hgt <= H[None, None, :]) & np.isfinite(t)[None, :, :]
        tt = np.where(valid, t[None, :, :], np.inf)
        k = np.argmin(tt, axis=2)                  # [rows, cols]
        t_obj = np.take_along_axis(tt, k[..., None], axis=2)[..., 0]
        with np.errstate(divide="ignore"):
            t_floor = np.where(dv[:, None] > 0, self.p.height * L[None, :] / dv[:, None], np.inf)
        img = np.empty((height, width, 3), float)
        img[:] = self.w.arena.background
        floor = t_floor < t_obj
        obj = np.isfinite(t_obj) & ~floor
        shade = 0.55 + 0.45 * ndot[np.arange(width)[None, :], k]
        img[obj] = (colours[k] * shade[..., None])[obj]
        if floor.any():
            fx = ox + t_floor * dirx[None, :]
            fz = oz + t_floor * dirz[None, :]
            fc = np.empty((height, width, 3), float)
            fc[:] = self.w.arena.floor_colour
            if self.w.arena.checker > 0:
                with np.errstate(invalid="ignore"):
                    parity = (np.floor(fx / self.w.arena.checker) + np.floor(fz / self.w.arena.checker)) % 2 == 1
                fc[parity] = self.w.arena.checker_colour
            img[floor] = fc[floor]
        if rng is not None and self.p.noise > 0:
            img += rng.normal(0.0, self.p.noise, img.shape)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def frame_bytes(self, x, z, phi, others, mode, width, height, zoom, x0, y0, rng=None) -> bytes:
        return to_wire(self.render(x, z, phi, others, width, height, zoom, x0, y0, rng), mode)
