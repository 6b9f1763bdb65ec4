"""Each fault mode is observable from the client side (API and control socket)."""
import os
import time

import pytest
import serial

from hil_helpers import ask, open_robot
from hil_stub.control import send_command

VERSION_LINE_LEN = 35


def version_bytes(port, wait=0.4):
    port.reset_input_buffer()
    port.write(b"V\r")
    time.sleep(wait)
    return port.read(port.in_waiting)


def test_corruption_and_drops(make_stub):
    st = make_stub()
    port = open_robot(st)
    clean = version_bytes(port)
    st.set_faults(1, corrupt_rate=0.3, direction="tx")
    damaged = [version_bytes(port) for _ in range(3)]
    assert all(len(d) == len(clean) for d in damaged) and any(d != clean for d in damaged)
    st.set_faults(1, corrupt_rate=0.0, drop_rate=0.3)
    assert all(len(version_bytes(port)) < len(clean) for _ in range(2))
    st.set_faults(1, drop_rate=0.0)
    assert version_bytes(port) == clean
    assert st.status()["robots"][0]["link"]["corrupted"] > 0
    port.close()


def test_added_latency_via_the_control_socket(make_stub):
    st = make_stub()
    port = open_robot(st)
    sock = st.run_dir / "control.sock"
    t0 = time.monotonic()
    ask(port, b"V", 2)
    base = time.monotonic() - t0
    assert send_command(sock, "fault 1 latency_ms=300 direction=tx")["ok"]
    t0 = time.monotonic()
    assert ask(port, b"V", 2)[0].startswith(b"v,")
    assert time.monotonic() - t0 > base + 0.28
    assert send_command(sock, "fault 1 lag=3") == {"ok": False, "error": "\"unknown fault 'lag'\""}
    port.close()


def test_hang_up_and_reconnect(make_stub):
    st = make_stub()
    port = open_robot(st)
    link = st.robot(1).pty.link_path
    st.hang_up(1, duration=0.5)
    with pytest.raises(serial.SerialException):
        port.write(b"V\r")
        port.read(10)
    assert not os.path.lexists(link)
    port.close()
    st.wait_sim(0.6)
    assert os.path.realpath(link) == st.robot(1).pty.device
    port = open_robot(st, banner=False)
    assert ask(port, b"V", 2)[0].startswith(b"v,")
    port.close()


def test_robot_that_stops_responding(make_stub):
    st = make_stub()
    port = open_robot(st)
    port.timeout = 0.5
    assert send_command(st.run_dir / "control.sock", "freeze 1")["ok"]
    port.write(b"V\r")
    assert port.read(10) == b""
    st.freeze(1, False)
    assert ask(port, b"V", 2)[0].startswith(b"v,")
    port.close()
