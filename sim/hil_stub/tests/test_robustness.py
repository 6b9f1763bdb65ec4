"""Garbage from a client never stops a virtual robot; other J windows render as requested."""
import math
import random

import numpy as np

from hil_stub.world.loader import default_world
from mas_protocol.serial import RESYNC_STOP as RESYNC   # garbage may have started a stream

from hil_helpers import ask, batch, open_robot, read_banner, wait_quiet


def test_garbage_then_resync_keeps_the_robot_alive(make_stub):
    st = make_stub(robots=2)
    port = open_robot(st)
    rng = random.Random(4)
    to_robot = wait_quiet(st.status)["link"]["to_robot"]
    for _ in range(5):
        port.write(bytes(rng.randrange(256) for _ in range(300)))
        st.wait_sim(0.05)
    port.write(RESYNC)
    wait_quiet(st.status, to_robot=to_robot + 5 * 300 + len(RESYNC), settle=0.2)
    port.reset_input_buffer()                  # the replies to the garbage
    assert ask(port, b"S") == [b"s\r\n"]
    assert ask(port, b"V", 2)[0].startswith(b"v,")
    assert st.error is None and st.robot(2).boots == 1
    port.close()


def test_garbage_packets_in_the_bootloader_get_n_and_nothing_is_stored(make_stub):
    st = make_stub(boot_window=1.1)
    port = open_robot(st)
    ask(port, b"R")
    port.write(b"\xC1")
    assert port.read(2) == b"qK"
    junk = bytes([0x10, 0x20, 0x30, 0x60]) + bytes(range(97))     # 101 bytes, bad checksum
    port.write(junk * 2)
    assert port.read(2) == b"NN"
    read_banner(port)                                            # byte timeout, then boot
    assert st.flash_log(1)["rows"] == {} and st.flash_log(1)["packets_bad"] == 2
    port.close()


def test_grey_window_of_another_size_shows_the_target(make_stub):
    world = default_world()
    world.camera.hfov = math.radians(56.0)        # wide lens: floor visible below a near target
    st = make_stub(world=world)
    port = open_robot(st)
    assert ask(port, b"J,0,60,40,4") == [b"j\r\n"]
    assert ask(port, b"I") == [b"i,0,60,40,4,2400\r\n"]
    cx, cz = st.world.cylinders[0].centre
    st.teleport(1, cx, cz - 30.0, math.pi / 2)
    st.wait_sim(0.05)
    img = batch(port, ["I"], image_size=2400)["I"]
    assert (img.mode, img.width, img.height) == (0, 60, 40)
    grey = img.array()
    cols = np.nonzero((grey < 40).any(axis=0))[0]
    assert len(cols) >= 15 and abs(cols.mean() - 29.5) < 3
    assert grey[-1].mean() > 100                                 # floor below the target
    port.close()
