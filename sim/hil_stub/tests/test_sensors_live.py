"""IR and camera through the firmware: readings rise near a wall; a target shows in a frame."""
import math
import struct

import numpy as np

from hil_helpers import IMG, PROX, batch, open_robot, rgb565_to_grey, speed_cmd


def test_ir_rises_as_the_robot_nears_a_wall(make_stub):
    st = make_stub(time_scale=4.0)
    port = open_robot(st)
    st.teleport(1, 60.0, 222.0, math.pi / 2)         # facing the far wall (z = 240), 18 cm away
    port.write(speed_cmd(150, 150) + b"\x00")
    front = []
    for _ in range(14):
        st.wait_sim(0.5)
        prox = struct.unpack("<8h", batch(port, bytes([PROX]), 16))
        front.append(prox[0] + prox[7])
    port.write(speed_cmd(0, 0) + b"\x00")
    assert front[0] < 50 and front[-1] > 1000
    rising = sum(b >= a - 30 for a, b in zip(front, front[1:]))
    assert rising >= len(front) - 2, front
    assert st.robot(1).body.z <= 240 - 3.5 + 1e-6    # pushed against, never into, the wall
    port.close()


def dark_columns(reply: bytes):
    assert reply[:3] == bytes([1, 40, 40])
    grey = rgb565_to_grey(reply[3:], 40, 40)
    return np.nonzero((grey < 40).any(axis=0))[0]


def test_target_visible_in_a_camera_frame_when_in_view(make_stub):
    st = make_stub()
    port = open_robot(st)
    cx, cz = st.world.cylinders[0].centre
    st.teleport(1, cx, cz - 30.0, math.pi / 2)
    st.wait_sim(0.05)
    cols = dark_columns(batch(port, bytes([IMG]), 3203))
    assert len(cols) >= 8 and abs(cols.mean() - 19.5) < 2
    st.teleport(1, cx, cz - 30.0, -math.pi / 2)      # turned away
    st.wait_sim(0.05)
    assert len(dark_columns(batch(port, bytes([IMG]), 3203))) == 0
    port.close()
