"""The command: endpoints printed, ready line, clean stop on SIGTERM; the time scale."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import serial

from hil_helpers import ask, batch

ROOT = Path(__file__).resolve().parents[3]


def test_command_prints_endpoints_and_stops_on_sigterm(firmware, tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "sim/hil_stub"), str(ROOT / "protocol/python")]))
    run = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "hil_stub", "--robots", "2", "--vrpn-port", "0",
                          "--time-scale", "2", "--boot-window", "0.05", "--run-dir", str(run)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        lines = []
        while not lines or lines[-1] != "hil_stub ready":
            line = p.stdout.readline()
            assert line, p.stderr.read()
            lines.append(line.strip())
        robots = [ln.split() for ln in lines if ln.startswith("robot ")]
        assert [r[1:3] for r in robots] == [["1", "epuck1"], ["2", "epuck2"]]
        assert all(os.path.realpath(r[4]) == r[3] for r in robots)
        assert any(ln.startswith("vrpn 127.0.0.1:") for ln in lines)
        port = serial.Serial(robots[1][4], 115200, timeout=2)
        time.sleep(0.2)                    # past the boot banner
        port.reset_input_buffer()
        assert ask(port, b"V", 2)[0].startswith(b"v,")
        port.close()
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=10) == 0
        assert not os.path.lexists(robots[0][4]) and not (run / "control.sock").exists()
    finally:
        if p.poll() is None:
            p.kill()


def test_bad_world_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "w.toml"
    bad.write_text("[arena]\nwidht = 3\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "sim/hil_stub"), str(ROOT / "protocol/python")]))
    r = subprocess.run([sys.executable, "-m", "hil_stub", "--world", str(bad)], capture_output=True,
                       text=True, env=env, timeout=30)
    assert r.returncode == 2 and "unknown key 'arena.widht'" in r.stderr


def test_time_scale_runs_world_and_link_faster(make_stub):
    st = make_stub(time_scale=4.0)
    w0, s0 = time.monotonic(), st.sim_time()
    time.sleep(0.5)
    ratio = (st.sim_time() - s0) / (time.monotonic() - w0)
    assert 3.3 < ratio < 4.4
    assert abs(st.mission_time() - st.clock.now()) < 0.1 * 4
    port = serial.Serial(str(st.robot(1).pty.link_path), 115200, timeout=2)
    t0 = time.monotonic()
    assert batch(port, ["I"])["I"].size == 3200
    wall = time.monotonic() - t0
    assert 0.85 * 0.278 / 4 < wall < 1.3 * 0.278 / 4 + 0.01
    port.close()
