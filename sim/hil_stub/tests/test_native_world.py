"""The native world (hil_world, used by the HIL and the batch) against the Python reference
models it replaced: the same IR readings, images and trajectories, within stated tolerances.

Tolerances: noise-free IR readings equal to the ADC count; noise-free images equal in every
pixel but 1 in 1000 (a ray grazing an edge may round the other way); wheel-step trajectories,
collisions included, within 1e-6 cm; noise means and spreads within a few per cent."""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from hil_stub import native
from hil_stub.physics.collide import Collider
from hil_stub.physics.drive import Body, Drive
from hil_stub.sensors.camera import Camera
from hil_stub.sensors.ir import IrSensors
from hil_stub.sensors.scene import Scene
from hil_stub.world.generator import random_world
from hil_stub.world.loader import default_world


class _NoNoise:
    def standard_normal(self, n):
        return np.zeros(n)


def _pair(world):
    nw = native.build(world)
    for i, r in enumerate(world.robots):
        nw.add_robot(*r.start, 1.0, 1.0, 1.0, list(r.colour), native.link_rate(world), i)
    s = Scene(world)
    return nw, s


def _worlds():
    return [default_world(), random_world(3), random_world(11)]


def _random_pose(rng, world):
    return (rng.uniform(3.6, world.arena.width - 3.6), rng.uniform(3.6, world.arena.length - 3.6),
            rng.uniform(-math.pi, math.pi))


@pytest.mark.parametrize("wi", range(3))
def test_ir_readings_equal_the_reference_without_noise(wi):
    world = _worlds()[wi]
    nw, scene = _pair(world)
    ir = IrSensors(world, scene)
    rng = np.random.default_rng(wi)
    near = 0
    for _ in range(400):
        x, z, phi = _random_pose(rng, world)
        nw.set_pose(0, x, z, phi)
        others = [(p[0], p[1]) for p in nw.poses()[1:]]
        want = [v for _a, v in ir.read(x, z, phi, others, _NoNoise())]
        got = [v for _a, v in nw.ir(0, noise=False)]
        assert got == want, (x, z, phi)
        near += any(want)
    assert near > 40          # the poses did test reflections, not only open floor


@pytest.mark.parametrize("wi", range(3))
def test_images_equal_the_reference_without_noise(wi):
    world = _worlds()[wi]
    nw, scene = _pair(world)
    cam = Camera(world, scene)
    rng = np.random.default_rng(10 + wi)
    differ = total = 0
    for k in range(120):
        x, z, phi = _random_pose(rng, world)
        nw.set_pose(0, x, z, phi)
        others = [(p[0], p[1], world.robots[j + 1].colour) for j, p in enumerate(nw.poses()[1:])]
        w, h, zoom = [(40, 40, 8), (80, 60, 4), (16, 12, 1)][k % 3]
        want = cam.render(x, z, phi, others, w, h, zoom, -1, -1, None)
        got = nw.render(0, w, h, zoom, -1, -1, noise=False)
        assert got.shape == want.shape
        differ += int((got != want).any(axis=2).sum())
        total += w * h
    assert differ <= total / 1000


def test_wire_bytes_equal_the_reference_packing():
    from hil_stub.sensors.camera import to_wire
    world = default_world()
    nw, scene = _pair(world)
    img = nw.render(0, noise=False)
    for mode in (0, 1):
        assert nw.render_wire(0, mode, noise=False) == to_wire(img, mode)


def test_image_and_ir_noise_have_the_reference_spread():
    world = default_world()
    nw, scene = _pair(world)
    clean = nw.render(0, noise=False).astype(float)
    d = np.stack([nw.render(0).astype(float) - clean for _ in range(50)])
    assert abs(d.mean()) < 0.05 and d.std() == pytest.approx(world.camera.noise, rel=0.05)
    # IR: a robot 2 cm from a wall, straight at it (sensors 0 and 7 see it).
    x, z = 60.0, world.arena.length - 3.5 - 2.0
    nw.set_pose(0, x, z, math.pi / 2)
    ir = IrSensors(world, scene)
    others = [(p[0], p[1]) for p in nw.poses()[1:]]
    ref = np.array([[v for _a, v in ir.read(x, z, math.pi / 2, others, np.random.default_rng(s))]
                    for s in range(400)], float)
    got = np.array([[v for _a, v in nw.ir(0)] for _ in range(2000)], float)
    for s in (0, 7):
        assert got[:, s].mean() == pytest.approx(ref[:, s].mean(), rel=0.03)
        assert got[:, s].std() == pytest.approx(ref[:, s].std(), rel=0.15)


def test_trajectories_with_collisions_equal_the_reference():
    """Three robots driven by the same wheel steps (into walls, boxes and each other) end
    where the Python drive and collider put them."""
    world = default_world()
    nw, scene = _pair(world)
    col = Collider(scene, world.physics.robot_radius)
    drives = [Drive(world.odometry, random.Random(i)) for i in range(len(world.robots))]
    bodies = [Body(*r.start) for r in world.robots]
    rng = np.random.default_rng(5)
    contacts = 0
    for _ in range(300):
        speeds = [tuple(rng.uniform(-400, 1000, 2)) for _ in bodies]
        nw.drive(speeds, 0.01, 10)
        for _ in range(10):
            for b, d, (sl, sr) in zip(bodies, drives, speeds):
                d.advance(b, sl * 0.01, sr * 0.01)
            contacts += col.resolve(bodies)
    assert contacts > 100                       # the robots did hit things
    for b, p in zip(bodies, nw.poses()):
        assert p[0] == pytest.approx(b.x, abs=1e-6) and p[1] == pytest.approx(b.z, abs=1e-6)
        assert math.remainder(p[2] - b.phi, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_hil_robot_drives_the_commanded_arc_in_both_worlds(make_stub):
    """The full HIL path (pty, link, firmware, drive) in the native and the Python world: a
    commanded arc (left 300, right 250 steps/s) keeps the robot on the circle of radius
    B/2 (vL + vR)/(vL - vR) = 29.15 cm, whenever the commands happen to arrive."""
    from hil_helpers import open_robot
    world = default_world()
    world.boxes, world.cylinders = [], []
    radius = 5.3 / 2 * 550 / 50
    cx, cz = 40.0 + radius, 60.0               # facing +z, turning right: centre on +x
    for impl in ("native", "python"):
        st = make_stub(world=world, world_impl=impl, link_profile="ideal")
        port = open_robot(st)
        st.teleport(1, 40.0, 60.0, math.pi / 2)
        port.write(b"D,300,250\r")
        assert port.readline() == b"d\r\n"
        st.wait_sim(3.0)
        with st.lock:
            b = st.robot(1).body
            x, z = b.x, b.z
        assert math.hypot(x - 40.0, z - 60.0) > 8, impl           # it moved: 3.5 cm/s for ~3 s
        assert math.hypot(x - cx, z - cz) == pytest.approx(radius, abs=0.3), impl
        port.close()
        st.stop()
