"""A whole simulated mission, every component its own process over real ptys and real Zenoh:
it reaches its completion threshold and leaves a complete run folder; and it survives an agent
host killed mid-run. Asserted on outcomes and in mission time: how far the world trailed the
mission clock is a property of the machine, recorded (world_max_lag_s), not asserted."""
import json
import os
import signal
import subprocess

import pytest

from e2e_helpers import Mission, finish, mas_command, mission_wall_budget, start_mission

pytestmark = [pytest.mark.slow, pytest.mark.timeout(mission_wall_budget() + 120)]


def test_two_robot_mission_reaches_completion(tmp_path, mas_env, record_property):
    run = tmp_path / "run"
    rc, out = finish(start_mission(run, mas_env))
    assert rc == 0, out[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"] == "completed"
    record_property("world_max_lag_s", summary.get("world_max_lag_s"))   # information only
    print(f"world_max_lag_s {summary.get('world_max_lag_s')}")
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
    r = subprocess.run(mas_command("report", str(run)), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert list((run / "report").glob("final*.png"))
    # Both robots moved (distance from their wheel step counters).
    per_robot = metrics["robots"]
    for rid in ("1", "2"):
        assert per_robot[rid]["distance_cm"] > 20, per_robot


def test_mission_goes_on_when_an_agent_host_is_killed(tmp_path, mas_env):
    run = tmp_path / "run"
    mission = Mission(run, mas_env)
    pids = mission.wait_running()
    os.kill(pids["agent_host_2"], signal.SIGKILL)
    rc, out = mission.finish()
    assert rc == 0, out[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"] == "completed"
    # The tool's supervisor restarts it (a new epoch: its observations count from its first).
    assert any(r["component"] == "agent_host_2" and r["recovery_s"] is not None for r in summary["restarts"]), summary
    assert "agent_host_2 back after" in out
