"""Per-robot world keys: a robot's own IR sensor bias (robots[].ir_offsets) reads in open space
as an uncalibrated e-puck's does and the firmware's K removes it, and its sensors' own
sensitivity (robots[].ir_gains) scales what they see, in both world implementations;
a robot's agent-host settings (robots[].agent) are kept for the launcher; unknown or malformed
per-robot keys are refused naming the key."""
from __future__ import annotations

import math

import pytest

from hil_helpers import batch, open_robot
from hil_stub.world.loader import WorldError, default_world, world_from_dict

OFFSETS = (40, 0, 0, 120, 0, 0, 0, 90)


def _robot(**extra) -> dict:
    return {"id": 1, "name": "a", "start": [20, 20, 90], **extra}


@pytest.mark.parametrize("impl, profile", [("native", "ideal"), ("python", "ideal")])
def test_ir_offsets_read_in_open_space_until_k_removes_them(make_stub, impl, profile):
    w = default_world()
    w.robots = w.robots[:1]
    w.boxes, w.cylinders, w.walls = [], [], []        # nothing but the arena's walls
    w.robots[0].ir_offsets = OFFSETS
    w.ir.noise = w.ir.noise_near = 0.0
    w.ir.ambient_noise = 0.0
    st = make_stub(world=w, link_profile=profile, world_impl=impl)
    st.teleport(1, 60.0, 120.0, math.pi / 2)          # the middle of the arena: open space
    port = open_robot(st)
    st.wait_sim(0.1)                                   # fresh IR samples at the new place
    before = batch(port, ["N"])["N"]
    port.write(b"K\r")
    port.timeout = 30
    assert port.readline().startswith(b"k,")           # starting
    assert b"finished" in port.readline()              # about a second of robot time later
    after = batch(port, ["N"])["N"]
    port.close()
    assert tuple(before) == OFFSETS
    assert tuple(after) == (0,) * 8


@pytest.mark.parametrize("impl", ["native", "python"])
def test_ir_gains_scale_what_a_sensor_sees(make_stub, impl):
    w = default_world()
    w.robots = w.robots[:1]
    w.boxes, w.cylinders, w.walls = [], [], []
    w.robots[0].ir_gains = (2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    w.ir.noise = w.ir.noise_near = 0.0
    w.ir.ambient_noise = 0.0
    st = make_stub(world=w, link_profile="ideal", world_impl=impl)
    st.teleport(1, 60.0, w.arena.length - 7.0, math.pi / 2)   # facing the far wall, ~3 cm off
    port = open_robot(st)
    st.wait_sim(0.1)
    prox = batch(port, ["N"])["N"]
    port.close()
    assert prox[7] > 100                                # ps7 and ps0 see the wall alike...
    assert prox[0] == pytest.approx(2 * prox[7], abs=2)  # ...but ps0 is twice as sensitive


@pytest.mark.parametrize("extra, msg", [
    ({"ir_gains": [1.0] * 7 + [5.0]}, "robots[0].ir_gains: factors 0..4"),
    ({"ir_offset": [0] * 8}, "unknown key 'robots[0].ir_offset'"),
    ({"ir_offsets": [0] * 7}, "robots[0].ir_offsets: expected a list of 8"),
    ({"ir_offsets": [0] * 7 + [5000]}, "robots[0].ir_offsets: ADC counts 0..4095"),
    ({"agent": {"mu1": 0.5}}, "robots[0].agent: expected a table of [section] tables"),
    ({"agent": 3}, "robots[0].agent: expected a table"),
    ({"wheel_factor": [1, 1]}, "unknown key 'robots[0].wheel_factor'"),
])
def test_bad_per_robot_keys_are_refused_naming_the_key(extra, msg):
    with pytest.raises(WorldError, match=msg.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        world_from_dict({"robots": [_robot(**extra)]})


def test_agent_settings_of_a_robot_are_kept_for_its_agent_host():
    w = world_from_dict({"robots": [_robot(agent={"planner": {"mu1": 0.5}, "ir": {"calibrate": False}}),
                                    {"id": 2, "name": "b", "start": [40, 20, 90]}]})
    assert w.robots[0].agent == {"planner": {"mu1": 0.5}, "ir": {"calibrate": False}}
    assert w.robots[1].agent is None and w.robots[1].ir_offsets == (0,) * 8
