"""IR and camera through the firmware: readings rise near a wall; a target shows in a frame."""
import math
import numpy as np

from hil_helpers import batch, grey_of, open_robot


def test_ir_rises_as_the_robot_nears_a_wall(make_stub):
    st = make_stub(time_scale=4.0)
    port = open_robot(st)
    st.teleport(1, 60.0, 222.0, math.pi / 2)         # facing the far wall (z = 240), 18 cm away
    batch(port, [("D", 150, 150)])
    front = []
    for _ in range(14):
        st.wait_sim(0.5)
        prox = batch(port, ["N"])["N"]
        front.append(prox[0] + prox[7])
    batch(port, [("D", 0, 0)])
    assert front[0] < 50 and front[-1] > 1000
    rising = sum(b >= a - 30 for a, b in zip(front, front[1:]))
    assert rising >= len(front) - 2, front
    assert st.robot(1).body.z <= 240 - 3.5 + 1e-6    # pushed against, never into, the wall
    port.close()


def dark_columns(img):
    assert (img.mode, img.width, img.height) == (1, 40, 40)
    return np.nonzero((grey_of(img) < 40).any(axis=0))[0]


def test_target_visible_in_a_camera_frame_when_in_view(make_stub):
    st = make_stub()
    port = open_robot(st)
    cx, cz = st.world.cylinders[0].centre
    st.teleport(1, cx, cz - 30.0, math.pi / 2)
    st.wait_sim(0.05)
    cols = dark_columns(batch(port, ["I"])["I"])
    assert len(cols) >= 8 and abs(cols.mean() - 19.5) < 2
    st.teleport(1, cx, cz - 30.0, -math.pi / 2)      # turned away
    st.wait_sim(0.05)
    assert len(dark_columns(batch(port, ["I"])["I"])) == 0
    port.close()


def test_sensor_faults_stuck_ir_and_dead_camera(make_stub):
    st = make_stub()
    port = open_robot(st)
    st.teleport(1, 60.0, 170.0, math.pi / 2)         # open floor, 30 cm from anything
    st.stick_ir(1, 3, 3000)
    st.wait_sim(0.1)
    prox = batch(port, ["N"])["N"]
    assert prox[3] == 3000 and max(prox[:3] + prox[4:]) < 100, prox
    st.kill_camera(1)
    img = batch(port, ["I"])["I"]
    assert set(img.data) == {0}
    st.stick_ir(1, 3, None)
    st.kill_camera(1, False)
    st.wait_sim(0.1)
    assert batch(port, ["N"])["N"][3] < 100 and len(set(batch(port, ["I"])["I"].data)) > 1
    port.close()
