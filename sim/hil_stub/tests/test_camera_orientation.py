"""Camera mounting end to end in the HIL: a robot whose sensor is turned delivers its frames
turned (the upright scene rotated as the sensor sees it) and its firmware reports the mounting
in the streaming info packet, which the agent host uses to turn images upright."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from hil_helpers import batch, open_robot
from hil_stub.world.loader import WorldError, default_world, world_from_dict
from mas_protocol import serial as sp


def _world(orientation: int):
    w = default_world()
    w.robots = w.robots[:1]
    w.robots[0].camera_orientation = orientation
    w.camera.noise = 0.0                  # deterministic frames: exact comparisons
    return w


def _frame(make_stub, orientation: int) -> np.ndarray:
    st = make_stub(world=_world(orientation), link_profile="ideal")
    port = open_robot(st)
    st.teleport(1, 60.0, 150.0, math.pi / 2)    # facing boxes and the far wall
    st.wait_sim(0.05)
    img = batch(port, ["I"])["I"]
    port.close()
    st.stop()
    return img.array()


@pytest.mark.parametrize("orientation, quarter_turns", [(1, 1), (2, -1), (3, 2)])
def test_a_turned_sensor_delivers_the_scene_turned(make_stub, orientation, quarter_turns):
    upright = _frame(make_stub, 0)
    turned = _frame(make_stub, orientation)
    assert upright.std() > 5                      # the view has structure to compare
    assert np.array_equal(turned, np.rot90(upright, quarter_turns))


def test_the_firmware_reports_the_mounting_when_streaming(make_stub):
    st = make_stub(world=_world(1), link_profile="ideal")
    port = open_robot(st)
    port.write(sp.stream_command(20))
    rx = sp.StreamReceiver()
    info = None
    deadline = time.monotonic() + 30
    while info is None and time.monotonic() < deadline:
        for p in rx.feed(port.read(port.in_waiting or 1)):
            if p.type == sp.ST_INFO:
                info = p.fields()
    port.write(sp.STREAM_STOP)
    port.close()
    assert info is not None and info["orientation"] == 1


def test_world_files_refuse_an_unknown_mounting():
    with pytest.raises(WorldError, match="camera_orientation"):
        world_from_dict({"robots": [{"id": 1, "name": "a", "start": [20, 20, 90], "camera_orientation": 4}]})
