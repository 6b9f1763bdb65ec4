"""A client on a virtual e-puck's pty sees the firmware's protocol at the real link rate."""
import os
import time

from hil_helpers import BANNER, ask, batch, open_robot


def test_power_on_banner_then_version_and_help_in_ascii(make_stub):
    st = make_stub(boot_window=0.3)
    link = st.robot(1).pty.link_path
    assert os.path.realpath(link) == st.robot(1).pty.device and link.name == "robot1.tty"
    port = open_robot(st, banner=False)
    t0 = time.monotonic()
    assert port.read_until(BANNER).endswith(BANNER)
    assert time.monotonic() - t0 > 0.2           # silent while the bootloader listens
    v = ask(port, b"V", 2)
    assert v[0].startswith(b"v,Version") and v[1].startswith(b"HW version:")
    port.write(b"H\r")
    time.sleep(0.3)
    help_text = port.read(port.in_waiting)
    assert help_text.count(b"\r\n") >= 2 and b"Version" in help_text
    port.close()


def test_binary_sensor_batch(make_stub):
    st = make_stub()
    port = open_robot(st)
    reply = batch(port, ["N", "Q"])
    assert len(reply["N"]) == 8 and all(v >= 0 for v in reply["N"])
    assert reply["Q"] == (0, 0)
    port.write(b"D,300,-300\r")
    assert port.readline() == b"d\r\n"
    st.wait_sim(0.5)
    left, right = batch(port, ["Q"])["Q"]
    assert left > 100 and right < -100 and abs(left + right) < 20
    port.close()


def test_image_reply_takes_as_long_as_at_115200_baud(make_stub):
    st = make_stub()
    port = open_robot(st)
    durations = []
    for _ in range(3):
        t0 = time.monotonic()
        img = batch(port, ["I"])["I"]
        durations.append(time.monotonic() - t0)
        assert (img.mode, img.width, img.height, img.size) == (1, 40, 40, 3200)
    ideal = 3203 * 10 / 115200
    assert abs(min(durations) - ideal) / ideal < 0.10, durations
    port.close()
