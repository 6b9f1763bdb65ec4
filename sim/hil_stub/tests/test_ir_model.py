"""IR model: the reference's response table, headings, rising towards a wall, robots reflect."""
import math

import numpy as np
import pytest

from hil_stub.sensors.ir import TABLE_D, TABLE_V, IrSensors, response
from hil_stub.sensors.scene import Scene
from hil_stub.world import model as m


def quiet_world(**ir):
    w = m.World(ir=m.IrModel(noise=0.0, noise_near=0.0, ambient_noise=0.0, **ir))
    return w, IrSensors(w, Scene(w))


def test_table_and_fade():
    assert np.allclose(response(TABLE_D, 10.0), TABLE_V)
    assert response(np.array([1.25]), 10.0)[0] == pytest.approx((1466 + 601) / 2)
    assert response(np.array([8.5, 10.0, 30.0]), 10.0).tolist() == pytest.approx([33.5, 0.0, 0.0])


def test_front_sensors_rise_as_the_robot_nears_a_wall():
    w, ir = quiet_world()
    rng = np.random.default_rng(0)
    # facing the x = 0 wall; sensor radius 3.5 cm, so the gap to the wall is x - 3.5 (ps0 at 17 deg)
    values = [ir.read(x, 120.0, math.pi, [], rng)[0][1] for x in (14, 10, 8, 6, 5, 4)]
    assert values == sorted(values) and values[0] == 0 and values[-1] > 1000
    amb, refl = ir.read(3.5 + 2.0, 120.0, -math.pi / 2, [], rng)[2]   # ps2 faces the wall, 2 cm
    assert amb == 3800 and refl == 384


def test_headings_follow_frames_md():
    w, ir = quiet_world()
    rng = np.random.default_rng(0)
    left_wall = ir.read(6.0, 120.0, -math.pi / 2, [], rng)   # facing -z: the x = 0 wall is on the right
    vals = [v for _, v in left_wall]
    assert vals[2] == max(vals) and vals[5] == 0


def test_other_robots_reflect_and_noise_is_relative():
    w, ir = quiet_world()
    rng = np.random.default_rng(0)
    near = ir.read(60, 120, 0.0, [(60 + 7.0 + 1.0, 120)], rng)
    assert near[0][1] > 300 and near[7][1] > 300
    w2 = m.World(ir=m.IrModel(noise=0.1, noise_near=0.1, ambient_noise=0.0))
    ir2 = IrSensors(w2, Scene(w2))
    samples = np.array([ir2.read(8.0, 120, math.pi, [], rng)[0][1] for _ in range(400)], float)
    assert 0.06 < samples.std() / samples.mean() < 0.14
