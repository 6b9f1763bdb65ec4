"""Mocap frame -> arena frame (protocol/frames.md): positions in metres and quaternions (x, y,
z, w) in a Y-up or Z-up right-handed mocap frame become arena x, z in cm and a heading in rad,
from the full quaternion (the body's forward axis projected on the floor)."""
from __future__ import annotations

import math
from dataclasses import dataclass

AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
        "+z": (0, 0, 1), "-z": (0, 0, -1)}
PRESETS = ("motive-yup", "zup", "sim")
MIN_FLOOR_PROJECTION = 1e-6  # forward axis (unit) this close to vertical: heading undefined


class DegeneratePose(ValueError):
    """The pose cannot give an arena pose (zero quaternion, forward axis vertical)."""


@dataclass(frozen=True)
class FrameTransform:
    """arena (x, z) = offset_cm + scale * Rot(rotation_deg) * Flip * floor(pos)

    floor(pos) are the mocap's two horizontal coordinates as a right-handed pair (a, b) with
    the up axis: Y-up gives (x, -z), Z-up gives (x, y). `flip` mirrors b (a left-handed
    mocap set-up, or the thesis's (x, z) -> (x, y) mapping). Heading = the body's
    `forward_axis` rotated by the quaternion, projected on the floor, measured from +a toward
    +b, then flipped and rotated like the positions. scale: arena cm per mocap unit (100 for
    metres). Invariant: up_axis in {"y", "z"}, forward_axis in AXES, scale > 0.
    """
    up_axis: str = "y"
    flip: bool = False
    rotation_deg: float = 0.0
    offset_cm: tuple[float, float] = (0.0, 0.0)
    scale: float = 100.0
    forward_axis: str = "+x"

    def __post_init__(self):
        if self.up_axis not in ("y", "z"):
            raise ValueError(f"up_axis must be 'y' or 'z', got {self.up_axis!r}")
        if self.forward_axis not in AXES:
            raise ValueError(f"forward_axis must be one of {sorted(AXES)}, got {self.forward_axis!r}")
        if not (self.scale > 0 and math.isfinite(self.scale)):
            raise ValueError(f"scale must be a positive number, got {self.scale}")
        if len(self.offset_cm) != 2 or not all(math.isfinite(v) for v in self.offset_cm):
            raise ValueError(f"offset_cm must be two finite numbers, got {self.offset_cm}")
        if not math.isfinite(self.rotation_deg):
            raise ValueError(f"rotation_deg must be finite, got {self.rotation_deg}")
        th = math.radians(self.rotation_deg)
        object.__setattr__(self, "_theta", th)
        object.__setattr__(self, "_cos", math.cos(th))
        object.__setattr__(self, "_sin", math.sin(th))
        object.__setattr__(self, "_fwd", AXES[self.forward_axis])

    def apply(self, pos, quat) -> tuple[float, float, float]:
        """-> (x cm, z cm, heading rad in [-pi, pi)). Raises DegeneratePose."""
        f = forward(quat, self._fwd)
        if self.up_axis == "y":  # floor pair (a, b) = (x, -z)
            a, b, fa, fb = pos[0], -pos[2], f[0], -f[2]
        else:                    # floor pair (a, b) = (x, y)
            a, b, fa, fb = pos[0], pos[1], f[0], f[1]
        if math.hypot(fa, fb) < MIN_FLOOR_PROJECTION * _norm2(quat):  # f is scaled by |q|^2
            raise DegeneratePose("forward axis is vertical: heading undefined")
        if self.flip:
            b, fb = -b, -fb
        c, s, k = self._cos, self._sin, self.scale
        x = self.offset_cm[0] + k * (c * a - s * b)
        z = self.offset_cm[1] + k * (s * a + c * b)
        return x, z, wrap(math.atan2(fb, fa) + self._theta)


def _norm2(q) -> float:
    n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    if not n2 > 1e-18:
        raise DegeneratePose("zero quaternion")
    return n2


def forward(q, axis) -> tuple[float, float, float]:
    """The body axis `axis` (a signed unit axis) in the mocap frame, scaled by |q|^2: the
    columns of the rotation matrix of an unnormalised quaternion (heading needs no sqrt)."""
    x, y, z, w = q
    ax, ay, az = axis
    if ax:
        col = (w * w + x * x - y * y - z * z, 2 * (x * y + w * z), 2 * (x * z - w * y))
        s = ax
    elif ay:
        col = (2 * (x * y - w * z), w * w - x * x + y * y - z * z, 2 * (y * z + w * x))
        s = ay
    else:
        col = (2 * (x * z + w * y), 2 * (y * z - w * x), w * w - x * x - y * y + z * z)
        s = az
    return (s * col[0], s * col[1], s * col[2])


def wrap(a: float) -> float:
    """Angle into [-pi, pi)."""
    a = math.fmod(a + math.pi, 2 * math.pi)
    if a < 0:
        a += 2 * math.pi
    r = a - math.pi
    return r if r < math.pi else -math.pi


def preset(name: str, arena_cm: tuple[float, float] = (120.0, 240.0)) -> dict:
    """Transform settings of a preset (overridable key by key).

    motive-yup: Motive's default streaming (Y-up, metres), arena origin at the mocap origin.
    zup: Vicon, or Motive with Up Axis = Z (metres).
    sim: the HIL stub's Motive-like stream, origin at the arena centre: the exact inverse of
    x_m = (x - width/2)/100, z_m = -(z - length/2)/100, heading = rotation about +y_m.
    """
    if name == "motive-yup":
        return {"up_axis": "y"}
    if name == "zup":
        return {"up_axis": "z"}
    if name == "sim":
        w, l = arena_cm
        return {"up_axis": "y", "offset_cm": (w / 2.0, l / 2.0)}
    raise ValueError(f"unknown frame preset {name!r}; one of {', '.join(PRESETS)}")
