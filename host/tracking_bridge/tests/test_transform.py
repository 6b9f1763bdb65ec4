"""Mocap -> arena transform on hand-worked quaternions: Y-up and Z-up, a tilted body (where the
thesis's tilt-free formula is wrong), flip, rotation and offset, and the `sim` preset as the
exact inverse of the HIL stub's Motive-like mapping (protocol/frames.md)."""
from __future__ import annotations

import math
import random

import pytest

from tracking_bridge.transform import AXES, DegeneratePose, FrameTransform, forward, preset, wrap

S, C = math.sin, math.cos


def about_y(a):  # rotation by a about +y, quaternion (x, y, z, w)
    return (0.0, S(a / 2), 0.0, C(a / 2))


def test_yup_axes_and_heading():
    t = FrameTransform(up_axis="y")
    # Y-up right-handed: the floor pair is (x, -z); +x_m faces heading 0.
    assert t.apply((0.10, 0.03, -0.20), (0, 0, 0, 1)) == pytest.approx((10.0, 20.0, 0.0))
    # 90 deg about +y turns +x_m into -z_m, i.e. +b: heading +pi/2 (counter-clockwise).
    assert t.apply((0, 0, 0), about_y(math.pi / 2))[2] == pytest.approx(math.pi / 2)
    assert t.apply((0, 0, 0), about_y(-2.5))[2] == pytest.approx(-2.5)


def test_tilted_body_uses_the_full_quaternion():
    # heading 1.0 rad about +y, then a 0.3 rad roll about the body's forward (+x) axis:
    # q = q_y(1.0) * q_x(0.3) = (c1 s2, s1 c2, -s1 s2, c1 c2) with half angles 0.5, 0.15.
    s1, c1, s2, c2 = S(0.5), C(0.5), S(0.15), C(0.15)
    q = (c1 * s2, s1 * c2, -s1 * s2, c1 * c2)
    heading = FrameTransform(up_axis="y").apply((0, 0, 0), q)[2]
    assert heading == pytest.approx(1.0, abs=1e-12)
    x, y, z, w = q
    thesis = math.atan2(2 * y * w, 1 - 2 * y * y)  # the tilt-free shortcut, sign-matched
    assert abs(thesis - 1.0) > 0.01
    # a 0.4 rad pitch (nose up, about body +z) keeps the forward axis in the same vertical plane
    s3, c3 = S(0.2), C(0.2)
    q = (s1 * s3, s1 * c3, c1 * s3, c1 * c3)  # q_y(1.0) * q_z(0.4)
    assert FrameTransform(up_axis="y").apply((0, 0, 0), q)[2] == pytest.approx(1.0, abs=1e-12)


def test_zup_flip_rotation_offset_and_scale():
    q = (0.0, 0.0, S(0.25), C(0.25))  # 0.5 rad about +z
    assert FrameTransform(up_axis="z").apply((0.3, 0.4, 1.0), q) == pytest.approx((30, 40, 0.5))
    flipped = FrameTransform(up_axis="z", flip=True).apply((0.3, 0.4, 1.0), q)
    assert flipped == pytest.approx((30, -40, -0.5))
    t = FrameTransform(up_axis="z", rotation_deg=90, offset_cm=(60, 120), scale=1000)
    assert t.apply((0.01, 0.02, 0), q) == pytest.approx((60 - 20, 120 + 10, 0.5 + math.pi / 2))
    assert FrameTransform(up_axis="z", forward_axis="+y").apply((0, 0, 0), (0, 0, 0, 1))[2] == \
        pytest.approx(math.pi / 2)


def test_sim_preset_inverts_the_hil_mapping():
    width, length = 120.0, 240.0
    t = FrameTransform(**preset("sim", (width, length)))
    rnd = random.Random(7)
    for _ in range(500):
        x, z, phi = rnd.uniform(0, width), rnd.uniform(0, length), rnd.uniform(-math.pi, math.pi)
        # HIL stub (frames.md): x_m = (x - w/2)/100, z_m = -(z - l/2)/100, heading = psi about +y_m
        pos = ((x - width / 2) / 100, 0.02, -(z - length / 2) / 100)
        ax, az, ah = t.apply(pos, about_y(phi))
        assert (ax, az) == pytest.approx((x, z), abs=1e-9)
        assert wrap(ah - phi) == pytest.approx(0, abs=1e-9)


def test_degenerate_and_invalid_settings():
    t = FrameTransform()
    with pytest.raises(DegeneratePose):
        t.apply((0, 0, 0), (0, 0, 0, 0))
    with pytest.raises(DegeneratePose):  # forward axis straight up: no heading
        t.apply((0, 0, 0), (0, 0, S(math.pi / 4), C(math.pi / 4)))
    with pytest.raises(ValueError, match="up_axis"):
        FrameTransform(up_axis="x")
    with pytest.raises(ValueError, match="unknown frame preset"):
        preset("vicon-ish")
    assert wrap(math.pi) == -math.pi and wrap(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_forward_axis_matches_vector_rotation_for_any_quaternion():
    """forward() (matrix columns of an unnormalised q) against q v q* computed directly."""
    rnd = random.Random(3)

    def qmul(a, b):
        ax, ay, az, aw = a
        bx, by, bz, bw = b
        return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)

    for _ in range(300):
        q = tuple(rnd.uniform(-2, 2) for _ in range(4))
        n2 = sum(v * v for v in q)
        for axis in AXES.values():
            rotated = qmul(qmul(q, (*axis, 0.0)), (-q[0], -q[1], -q[2], q[3]))[:3]
            assert forward(q, axis) == pytest.approx(rotated, abs=1e-9 * n2)


def test_apply_matches_the_written_formula_in_every_configuration():
    """apply() folds its constants at construction; check it against frames.md's formula
    spelled out with forward() for every up axis, forward axis, flip and a rotation."""
    rnd = random.Random(11)
    for up in ("y", "z"):
        for fwd in AXES:
            for flip in (False, True):
                rot, off, k = rnd.uniform(-180, 180), (rnd.uniform(-50, 50), 7.0), 100.0
                t = FrameTransform(up_axis=up, flip=flip, rotation_deg=rot, offset_cm=off,
                                   scale=k, forward_axis=fwd)
                for _ in range(40):
                    pos = tuple(rnd.uniform(-2, 2) for _ in range(3))
                    q = tuple(rnd.uniform(-1, 1) for _ in range(4))
                    f = forward(q, AXES[fwd])
                    a, b, fa, fb = ((pos[0], -pos[2], f[0], -f[2]) if up == "y"
                                    else (pos[0], pos[1], f[0], f[1]))
                    if flip:
                        b, fb = -b, -fb
                    th = math.radians(rot)
                    want = (off[0] + k * (C(th) * a - S(th) * b), off[1] + k * (S(th) * a + C(th) * b))
                    x, z, h = t.apply(pos, q)
                    assert (x, z) == pytest.approx(want, abs=1e-9)
                    assert -math.pi <= h < math.pi
                    assert wrap(h - math.atan2(fb, fa) - th) == pytest.approx(0, abs=1e-9)
