"""The batch honours a world robot's own sensors and its agent-host settings as the full stack
does (batch_sim.robot_ir): the firmware's K and the agent host's start-up calibration take a
sensor's bias away, ir.calibrate = false leaves it, gains scale what a sensor reflects, and an
agent key the batch does not model is refused by name instead of ignored."""
import dataclasses
import os

import pytest

from mas_components import require_module  # noqa: E402

require_module("agent_core")

from batch_sim.mission import MissionSpec, run_mission  # noqa: E402
from batch_sim.robot_ir import RobotIr, robot_ir  # noqa: E402
from hil_stub.world.loader import load_world  # noqa: E402

SMALL = os.path.join(os.path.dirname(__file__), "..", "..", "..", "tests", "e2e", "small_world.toml")


def _run(**robot):
    w = load_world(SMALL)
    w.robots = [dataclasses.replace(r, **robot) for r in w.robots]
    return run_mission(MissionSpec(world=w, robots=2, seed=3, completion=0.5, time_limit_s=40.0, camera=False))


def test_the_firmware_reading_saturates_and_takes_gain_and_bias():
    s = RobotIr(gains=(2.0,) + (1.0,) * 7, offsets=(0, 50) + (0,) * 6)
    got = s.firmware([(3800.0, 100.2), (3800.0, 10.0)] + [(3800.0, 5000.0)] * 6)
    assert got == [200, 60] + [3800] * 6          # lit cannot go below 0: prox tops out at ambient


def test_a_biased_sensor_is_calibrated_away_at_start_up():
    plain = _run()
    biased = _run(ir_offsets=(300,) * 8)          # above the 235 threshold everywhere
    assert (biased.dist_left_cm, biased.prox_detections) == (plain.dist_left_cm, plain.prox_detections)
    uncalibrated = _run(ir_offsets=(300,) * 8, agent={"ir": {"calibrate": False}})
    assert uncalibrated.prox_detections > 5 * max(1, plain.prox_detections)   # every sensor "sees" a wall
    # ... and an ir.offsets the host is told about takes it away too
    told = _run(ir_offsets=(300,) * 8, agent={"ir": {"calibrate": False, "offsets": [300] * 8}})
    assert (told.dist_left_cm, told.prox_detections) != (uncalibrated.dist_left_cm, uncalibrated.prox_detections)
    assert told.prox_detections < uncalibrated.prox_detections / 5


def test_agent_keys_the_batch_does_not_model_are_refused_by_name():
    r = load_world(SMALL).robots[0]
    with pytest.raises(ValueError, match=r"robots\[0\]\.agent\.camera\.zoom.*does not model"):
        robot_ir(dataclasses.replace(r, agent={"camera": {"zoom": 2}}), 0)
    with pytest.raises(ValueError, match="wheel.factors"):
        robot_ir(dataclasses.replace(r, agent={"wheel": {"factors": [3.0, 1.0]}}), 0)
    s = robot_ir(dataclasses.replace(r, agent={"avoidance": {"thresholds": [300] * 8},
                                               "wheel": {"factors": [1.1, 0.9]}}), 0)
    assert s.thresholds == [300] * 8 and s.wheels(200, -1000) == (220, -900)
