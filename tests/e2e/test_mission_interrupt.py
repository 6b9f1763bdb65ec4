"""Ctrl-C during a mission: every agent host stops its robot, every process exits, and the run
folder is complete (records, summary saying it was interrupted)."""
import json
import signal

import pytest

from e2e_helpers import WALL_DEADLINE, Mission, mission_wall_budget, process_alive

pytestmark = [pytest.mark.slow, pytest.mark.timeout(mission_wall_budget() + 120)]


def test_ctrl_c_stops_robots_and_processes_and_keeps_records(tmp_path, mas_env):
    run = tmp_path / "run"
    mission = Mission(run, mas_env, "--completion", "0.95")
    pids = mission.wait_running()            # the mission loop runs, both agents drive their robots
    mission.proc.send_signal(signal.SIGINT)
    rc, out = mission.finish(timeout=WALL_DEADLINE)
    assert rc == 1, out[-2000:]
    assert "interrupted" in out
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"].startswith("interrupted")
    assert (run / "metrics.json").exists() and (run / "trajectories.csv").exists()
    for name, pid in pids.items():
        assert not process_alive(pid), f"{name} still running"
    for rid in (1, 2):
        log = (run / "logs" / f"agent_host_{rid}.log").read_text()
        assert "robot stopped" in log, log[-1500:]
