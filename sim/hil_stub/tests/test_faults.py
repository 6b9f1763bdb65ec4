"""Each fault mode is observable from the client side (API and control socket). Replies are
collected once the link has gone quiet in sim time; latencies are measured in sim time."""
import os

import pytest
import serial

from hil_helpers import ask, open_robot, wait_quiet
from hil_stub.control import send_command


def version_bytes(st, port):
    """Everything the robot answers to one V (however faults damage or drop it)."""
    port.reset_input_buffer()
    to_robot = wait_quiet(st.status)["link"]["to_robot"]
    port.write(b"V\r")
    wait_quiet(st.status, to_robot=to_robot + 2, settle=0.2)
    return port.read(port.in_waiting)


def test_corruption_and_drops(make_stub):
    st = make_stub()
    port = open_robot(st)
    clean = version_bytes(st, port)
    st.set_faults(1, corrupt_rate=0.3, direction="tx")
    damaged = [version_bytes(st, port) for _ in range(3)]
    assert all(len(d) == len(clean) for d in damaged) and any(d != clean for d in damaged)
    st.set_faults(1, corrupt_rate=0.0, drop_rate=0.3)
    assert all(len(version_bytes(st, port)) < len(clean) for _ in range(2))
    st.set_faults(1, drop_rate=0.0)
    assert version_bytes(st, port) == clean
    assert st.status()["robots"][0]["link"]["corrupted"] > 0
    port.close()


def test_added_latency_via_the_control_socket(make_stub):
    st = make_stub()
    port = open_robot(st)
    sock = st.run_dir / "control.sock"
    t0 = st.sim_time()
    ask(port, b"V", 2)
    base = st.sim_time() - t0
    assert send_command(sock, "fault 1 latency_ms=300 direction=tx")["ok"]
    t0 = st.sim_time()
    assert ask(port, b"V", 2)[0].startswith(b"v,")
    delayed = st.sim_time() - t0                   # surely contains the reply's flight
    assert delayed >= 0.3 and base < 0.25, (base, delayed)
    assert send_command(sock, "fault 1 lag=3") == {"ok": False, "error": "\"unknown fault 'lag'\""}
    port.close()


def test_hang_up_and_reconnect(make_stub):
    st = make_stub()
    port = open_robot(st)
    link = st.robot(1).pty.link_path
    t_hang = st.sim_time()                         # it reopens at t_hang + 1.5 or later
    st.hang_up(1, duration=1.5)
    with pytest.raises(serial.SerialException):
        port.write(b"V\r")
        port.read(10)
    gone = not os.path.lexists(link)
    assert gone or st.sim_time() >= t_hang + 1.5   # no link while hung up
    port.close()
    st.wait_sim(1.5)
    device = wait_quiet(st.status)["device"]       # it came back, same symlink
    assert os.path.realpath(link) == device == st.robot(1).pty.device
    port = open_robot(st)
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
