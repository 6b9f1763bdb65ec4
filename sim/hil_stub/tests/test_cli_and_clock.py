"""The command: endpoints printed, ready line, clean stop on SIGTERM; the time scale (checked in
sim time and on the mission clock, never on how fast this machine steps the world)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil_helpers import ask, batch, open_port, open_robot
from hil_stub.control import send_command

ROOT = Path(__file__).resolve().parents[3]


def stub_env() -> dict[str, str]:
    """The stub's own packages and the native world (hil_world, in the build tree) on the path,
    not the venv's pointer to whichever clone last ran set-up."""
    build_python = Path(os.environ.get("MAS_BUILD", ROOT / "build")) / "python"
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT / "sim/hil_stub"), str(ROOT / "protocol/python"), str(build_python)]))


def test_command_prints_endpoints_and_stops_on_sigterm(firmware, tmp_path):
    env = stub_env()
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
        port = open_port(robots[1][4], lambda: send_command(run / "control.sock", "status"), rid=2)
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
    env = stub_env()
    r = subprocess.run([sys.executable, "-m", "hil_stub", "--world", str(bad)], capture_output=True,
                       text=True, env=env, timeout=30)
    assert r.returncode == 2 and "unknown key 'arena.widht'" in r.stderr


def test_time_scale_runs_world_and_link_faster(make_stub):
    st = make_stub(time_scale=4.0)
    w0, c0, s0 = time.monotonic(), st.clock.now(), st.sim_time()
    time.sleep(0.5)
    s1, lag = st.sim_time(), st.status()["lag"]
    c1, w1 = st.clock.now(), time.monotonic()
    assert (c1 - c0) / (w1 - w0) == pytest.approx(4.0, rel=0.02)   # the mission clock runs x4
    assert st.mission_time() <= st.clock.now() + 1e-9              # the world never runs ahead
    # (it may run faster than x4 for a while: catching up after trailing)
    # it keeps pace, or says by how much it trails (a busy machine may not sustain x4)
    assert (s1 - s0) / (w1 - w0) > 3.3 or lag > 0.1, (s1 - s0, w1 - w0, lag)
    # the link runs on sim time: an image takes its 115200 baud time in sim seconds
    port = open_robot(st)
    ideal = 3203 * 10 / 115200
    took = []
    for _ in range(3):
        t0 = st.sim_time()
        assert batch(port, ["I"])["I"].size == 3200
        took.append(st.sim_time() - t0)
    assert min(took) > 0.97 * ideal and min(took) < 1.5 * ideal + 0.05, took
    port.close()
