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
        c, s, k = math.cos(th), math.sin(th), self.scale
        ax = self.forward_axis
        sign = -1.0 if ax[0] == "-" else 1.0
        cols = _COLUMNS[ax[1]]
        # floor pair (a, b): Y-up (x, -z), Z-up (x, y); flip mirrors b
        b_index, b_sign = (2, -1.0) if self.up_axis == "y" else (1, 1.0)
        if self.flip:
            b_sign = -b_sign
        for name, value in (("_theta", th), ("_kc", k * c), ("_ks", k * s),
                            ("_col_a", cols[0]), ("_col_b", cols[b_index]), ("_fa_sign", sign),
                            ("_fb_sign", sign * b_sign), ("_b_index", b_index), ("_b_sign", b_sign)):
            object.__setattr__(self, name, value)

    def apply(self, pos, quat) -> tuple[float, float, float]:
        """-> (x cm, z cm, heading rad in [-pi, pi)). Raises DegeneratePose. The per-sample
        path of the bridge: the two floor components of the forward axis only, constants
        folded in __post_init__."""
        qx, qy, qz, qw = quat
        n2 = qx * qx + qy * qy + qz * qz + qw * qw
        if not n2 > 1e-18:
            raise DegeneratePose("zero quaternion")
        fa = self._fa_sign * self._col_a(qx, qy, qz, qw)  # f is scaled by |q|^2
        fb = self._fb_sign * self._col_b(qx, qy, qz, qw)
        if math.hypot(fa, fb) < MIN_FLOOR_PROJECTION * n2:
            raise DegeneratePose("forward axis is vertical: heading undefined")
        a, b = pos[0], self._b_sign * pos[self._b_index]
        kc, ks = self._kc, self._ks
        h = math.atan2(fb, fa) + self._theta
        if not -math.pi <= h < math.pi:
            h = wrap(h)
        return self.offset_cm[0] + kc * a - ks * b, self.offset_cm[1] + ks * a + kc * b, h


# Rotation-matrix columns of an unnormalised quaternion (x, y, z, w), one function per
# component: _COLUMNS[axis][i] = component i of the body axis +axis in the mocap frame.
_COLUMNS = {
    "x": (lambda x, y, z, w: w * w + x * x - y * y - z * z,
          lambda x, y, z, w: 2 * (x * y + w * z),
          lambda x, y, z, w: 2 * (x * z - w * y)),
    "y": (lambda x, y, z, w: 2 * (x * y - w * z),
          lambda x, y, z, w: w * w - x * x + y * y - z * z,
          lambda x, y, z, w: 2 * (y * z + w * x)),
    "z": (lambda x, y, z, w: 2 * (x * z + w * y),
          lambda x, y, z, w: 2 * (y * z - w * x),
          lambda x, y, z, w: w * w - x * x - y * y + z * z),
}


def forward(q, axis) -> tuple[float, float, float]:
    """The body axis `axis` (a signed unit axis from AXES) in the mocap frame, scaled by |q|^2:
    a column of the rotation matrix of an unnormalised quaternion (heading needs no sqrt)."""
    i = next(k for k in range(3) if axis[k])
    cols = _COLUMNS["xyz"[i]]
    return tuple(axis[i] * col(*q) for col in cols)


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
