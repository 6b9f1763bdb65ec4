"""The agent host's start-up IR calibration against a HIL robot, without the rest of a mission:
a robot that starts close to a wall is calibrated all the same but the record and the log say
which sensor was not in open space; with the calibration off the configured offsets are used and
no K is sent. The agent is stopped by its bus session failing (no router), after the record."""
import json
import math
import subprocess

import pytest

from mas_cli import components


@pytest.fixture
def stub(tmp_path):
    from hil_stub.stub import Stub
    from hil_stub.world.loader import default_world
    w = default_world()
    w.robots = w.robots[:1]
    w.boxes, w.cylinders, w.walls = [], [], []
    w.ir.noise = w.ir.noise_near = w.ir.ambient_noise = 0.0
    st = Stub(world=w, robots=1, time_scale=1.0, boot_window=0.05, vrpn_port=None, run_dir=tmp_path / "hil",
              link_profile="ideal").start()
    yield st
    st.stop()


def _agent(stub, tmp_path, *extra):
    record = tmp_path / "cal.json"
    r = subprocess.run([components.agent_binary(), "--device", str(stub.robot(1).pty.link_path),
                        "--connect", f"tcp/127.0.0.1:{components.free_port()}", "--ir.calibration_file", str(record),
                        *extra], capture_output=True, text=True, timeout=120)
    assert "cannot open the Zenoh session" in r.stderr, r.stderr      # it got past the calibration
    return json.loads(record.read_text()), r.stderr


def test_a_robot_near_a_wall_is_said_not_to_be_in_open_space(stub, tmp_path):
    stub.teleport(1, 60.0, stub.world.arena.length - 5.0, math.pi / 2)   # front sensors ~1.5 cm off
    stub.wait_sim(0.1)
    cal, log = _agent(stub, tmp_path)
    assert cal["calibrated"] and cal["before_k"][0] > 235 and cal["before_k"][7] > 235, cal
    assert max(cal["after_k"]) < 5                # K took the wall for the offset...
    assert cal["offsets"] == [round(v) for v in cal["after_k"]]
    warned = " ".join(cal["warnings"])             # ...and the record and the log say so
    assert "ps0 read" in warned and "ps7 read" in warned and "ps3" not in warned, cal["warnings"]
    assert "IR calibration: ps0 read" in log


def test_calibration_off_uses_the_configured_offsets_and_sends_no_k(stub, tmp_path):
    stub.teleport(1, 60.0, 120.0, math.pi / 2)
    cal, log = _agent(stub, tmp_path, "--ir.calibrate", "false", "--ir.offsets", "1,2,3,4,5,6,7,8")
    assert not cal["calibrated"] and "ir.calibrate = false" in cal["error"], cal
    assert cal["offsets"] == [1, 2, 3, 4, 5, 6, 7, 8] and "before_k" not in cal
    assert "K done" not in log
