"""NatNet streaming (parsed with the tracking bridge's wire parser) and control-socket input
that must be rejected with a clear error, never a crash."""
import socket
import sys
from pathlib import Path

import pytest

from hil_stub.control import send_command

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "host" / "tracking_bridge"))


def test_natnet_frames_carry_every_body_and_flag_dropouts(make_stub):
    from tracking_bridge.sources import natnet_wire as wire
    st = make_stub(robots=2, natnet_port=0)
    cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    cmd.settimeout(2.0)
    cmd.sendto(wire.packet(0, wire.connect_payload((4, 1))), ("127.0.0.1", st.natnet.command_port))

    def next_frame():
        while True:
            msg, payload = wire.split_packet(cmd.recv(65536))
            if msg == 7:
                return wire.parse_frame(payload, (4, 1))

    fr = next_frame()
    assert sorted(b[0] for b in fr.bodies) == [1, 2] and all(b[3] for b in fr.bodies)
    x_m = fr.bodies[0][1][0]
    assert x_m == pytest.approx((st.robot(1).body.x - 60) / 100, abs=1e-3)
    st.mocap_dropout(2, 1.0)
    flags = [[b[3] for b in sorted(next_frame().bodies)] for _ in range(60)]   # drains old frames
    assert flags[-1] == [True, False] and flags.count([True, True]) < 40
    cmd.close()


@pytest.mark.parametrize("line, words", [
    ("", "empty"), ("bogus 1", "unknown command"), ("fault 9 drop_rate=0.1", "no robot"),
    ("fault 1 drop_rate=2", "out of range"), ("fault 1 drop_rate", "key=value"),
    ("hangup", "missing"), ("teleport 1 x 2 3", "could not convert"),
    ("fault 1 direction=up", "direction"), ("mocap_rate -5", "rate"),
])
def test_bad_control_commands_get_an_error_reply(make_stub, line, words):
    st = make_stub()
    reply = send_command(st.run_dir / "control.sock", line or " ")
    assert reply["ok"] is False and words in reply["error"]
    assert send_command(st.run_dir / "control.sock", "status")["ok"] is True


def test_start_up_faults_from_the_world_file(make_stub):
    from hil_stub.world.loader import default_world
    from hil_stub.world import model as m
    w = default_world()
    w.robots[0].faults = m.Faults(frozen=True)
    st = make_stub(world=w, robots=2)
    status = {r["id"]: r for r in send_command(st.run_dir / "control.sock", "status")["robots"]}
    assert status[1]["faults"]["frozen"] is True and status[2]["faults"]["frozen"] is False
    st.wait_sim(0.2)
    assert st.robot(1).boots == 0 and st.robot(2).boots == 1


def test_status_reports_the_firmware_state(make_stub):
    from hil_helpers import ask, open_robot
    st = make_stub()
    port = open_robot(st)
    assert ask(port, b"D,200,-1500") == [b"d\r\n"]
    assert ask(port, b"L,9,1") == [b"l\r\n"]
    r = send_command(st.run_dir / "control.sock", "status")["robots"][0]
    assert r["speeds"] == [200, -1000] and r["leds"] == 0xFF and r["watchdog_trips"] == 0
    port.close()
