"""Differential drive from steps, thesis odometry error (eq. 2-7, 2-8), collisions."""
import math
import random

import pytest

from hil_stub.physics.collide import Collider
from hil_stub.physics.drive import AXLE, CM_PER_STEP, Body, Drive
from hil_stub.sensors.scene import Scene
from hil_stub.world import model as m
from hil_stub.world.geometry import point_box_distance
from hil_stub.world.loader import default_world


def run(drive, body, left, right, n=1000):
    for _ in range(n):
        drive.advance(body, left, right)


def test_straight_and_turn_in_place():
    d = Drive(m.Odometry(), random.Random(0))
    b = Body(10.0, 10.0, math.pi / 2)
    run(d, b, 1, 1)                                   # 1000 steps = one wheel turn
    assert b.z - 10.0 == pytest.approx(math.pi * 4.1, rel=1e-9) and b.x == pytest.approx(10.0)
    b = Body(0.0, 0.0, 0.0)
    steps = round(math.pi * AXLE / 2 / CM_PER_STEP)   # half a turn, wheels opposite
    for _ in range(steps):
        d.advance(b, -1, 1)
    assert abs(b.phi) == pytest.approx(math.pi, abs=0.01) and math.hypot(b.x, b.z) < 1e-6


def test_left_turn_increases_heading():
    d = Drive(m.Odometry(), random.Random(0))
    b = Body(0, 0, 0)
    run(d, b, 1, 2, 100)
    assert b.phi > 0 and b.z > 0


def test_systematic_error_follows_eq_2_7_and_2_8():
    dR, dL, dB = 1.02, 0.99, 1.05
    d = Drive(m.Odometry(dR=dR, dL=dL, dB=dB), random.Random(0))
    b = Body(0, 0, 0)
    d.advance(b, 10, 30)
    vR, vL = 30 * CM_PER_STEP, 10 * CM_PER_STEP
    assert b.phi == pytest.approx((dR * vR - dL * vL) / (dB * AXLE))
    assert math.hypot(b.x, b.z) == pytest.approx((dR * vR + dL * vL) / 2, rel=1e-3)


def test_wheel_mismatch_is_seeded_per_robot():
    o = m.Odometry(wheel_mismatch=0.02)
    a, b, c = Drive(o, random.Random(1)), Drive(o, random.Random(1)), Drive(o, random.Random(2))
    assert (a.dR, a.dL) == (b.dR, b.dL) != (c.dR, c.dL)


def test_no_interpenetration_when_driven_into_everything():
    w = default_world()
    scene = Scene(w)
    col = Collider(scene, 3.5)
    box, cyl = w.boxes[0], w.cylinders[0]
    bodies = [Body(5, 120, math.pi), Body(box.centre[0] - 20, box.centre[1], 0.0),
              Body(cyl.centre[0], cyl.centre[1] - 15, math.pi / 2), Body(60, 170, 0), Body(75, 170, math.pi)]
    d = Drive(m.Odometry(), random.Random(0))
    for _ in range(3000):                             # ~39 cm of pushing each
        for b in bodies:
            d.advance(b, 10, 10)
        col.resolve(bodies)
    assert bodies[0].x >= 3.5 - 1e-6
    assert point_box_distance(bodies[1].x, bodies[1].z, box) >= 3.5 - 1e-6
    assert math.dist((bodies[2].x, bodies[2].z), cyl.centre) >= 3.5 + 3.25 - 1e-6
    assert math.dist((bodies[3].x, bodies[3].z), (bodies[4].x, bodies[4].z)) >= 7.0 - 1e-5
