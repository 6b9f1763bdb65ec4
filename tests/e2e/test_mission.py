"""A whole simulated mission, every component its own process over real ptys and real Zenoh:
it reaches its completion threshold and leaves a complete run folder; and it survives an agent
host killed mid-run."""
import json
import os
import signal
import subprocess
import time

import pytest

from e2e_helpers import mas_command, start_mission

pytestmark = pytest.mark.slow


def _finish(proc, timeout=600):
    out, _ = proc.communicate(timeout=timeout)
    return proc.returncode, out


def test_two_robot_mission_reaches_completion(tmp_path, mas_env):
    run = tmp_path / "run"
    rc, out = _finish(start_mission(run, mas_env))
    assert rc == 0, out[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"] == "completed"
    # The world kept up with the mission clock (else robots move slow in mission time).
    assert summary["world_max_lag_s"] < 5.0
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["explored_fraction"] >= 0.55
    assert metrics["time_to_complete_s"] > 0
    # Every component logged to the run folder, and the records are there.
    for name in ("state_server", "hil_stub", "tracking_bridge", "agent_host_1", "agent_host_2"):
        assert (run / "logs" / f"{name}.log").stat().st_size > 0, name
    assert list(run.glob("*.mcap")) or list(run.glob("**/*.mcap"))
    assert list(run.glob("**/*.png"))
    # `epuck-mas report` regenerates the report of the finished run.
    for png in (run / "report").glob("final*.png"):
        png.unlink()
    r = subprocess.run(mas_command("report", str(run)), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert list((run / "report").glob("final*.png"))
    # Both robots moved (distance from their wheel step counters).
    per_robot = metrics["robots"]
    for rid in ("1", "2"):
        assert per_robot[rid]["distance_cm"] > 20, per_robot


def test_mission_goes_on_when_an_agent_host_is_killed(tmp_path, mas_env):
    run = tmp_path / "run"
    proc = start_mission(run, mas_env)
    deadline = time.monotonic() + 120
    pids = None
    while time.monotonic() < deadline and proc.poll() is None:
        p = run / "pids.json"
        if p.exists():
            pids = json.loads(p.read_text())
            if "agent_host_2" in pids:
                break
        time.sleep(0.2)
    assert pids and "agent_host_2" in pids, "mission did not start its agents"
    time.sleep(4)
    os.kill(pids["agent_host_2"], signal.SIGKILL)
    rc, out = _finish(proc)
    assert rc == 0, out[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"] == "completed"
    assert "2" in summary["dropped"]
    assert "robot 2 dropped out" in out
