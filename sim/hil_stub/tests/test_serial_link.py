"""A client on a virtual e-puck's pty sees the firmware's protocol at the real link rate (timed
in sim time, so a busy machine changes nothing)."""
import os

from hil_helpers import BANNER, ask, batch, boots, open_robot, wait_quiet


def test_power_on_banner_then_version_and_help_in_ascii(make_stub):
    st = make_stub(boot_window=0.3)
    link = st.robot(1).pty.link_path
    assert os.path.realpath(link) == st.robot(1).pty.device and link.name == "robot1.tty"
    port = open_robot(st)
    t0, n = boots(st)
    st.power_cycle(1)
    heard = b""
    while boots(st)[1] == n:                     # silent while the bootloader listens
        heard += port.read(port.in_waiting)
        assert not heard or st.sim_time() >= t0 + 0.3, heard
    heard += port.read(len(BANNER) - len(heard))
    assert heard == BANNER                       # then the banner, and only it
    v = ask(port, b"V", 2)
    assert v[0].startswith(b"v,Version") and v[1].startswith(b"HW version:")
    to_robot = wait_quiet(st.status)["link"]["to_robot"]
    port.write(b"H\r")
    wait_quiet(st.status, to_robot=to_robot + 2, settle=0.2)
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
    st = make_stub(link_profile="ideal")
    port = open_robot(st)
    durations = []
    for _ in range(5):
        t0 = st.sim_time()
        img = batch(port, ["I"])["I"]
        durations.append(st.sim_time() - t0)     # sim time: contains the whole reply
        assert (img.mode, img.width, img.height, img.size) == (1, 40, 40, 3200)
    ideal = 3203 * 10 / 115200
    assert min(durations) >= 0.99 * ideal and min(durations) < 1.10 * ideal, durations
    port.close()


def test_bluetooth_profile_takes_the_thesis_0_4_to_0_5_s_per_colour_image(make_stub):
    """The default link: a polled 40x40 RGB565 image takes 0.4-0.5 s of sim time, as the thesis
    measured over the e-puck's Bluetooth (ch. 3), where the bare 115200 wire needs 0.278 s."""
    st = make_stub()
    assert st.status()["robots"][0]["link"]["profile"] == "bluetooth"
    port = open_robot(st)
    durations = []
    for _ in range(8):
        t0 = st.sim_time()
        img = batch(port, ["I"])["I"]
        durations.append(st.sim_time() - t0)
        assert img.size == 3200
    # The shortest of eight: the test thread's own delays (a busy machine) only add to a sample.
    assert 0.38 <= min(durations) <= 0.47, durations
    assert max(durations) - min(durations) > 0.002          # per-packet latency has jitter
    port.close()
