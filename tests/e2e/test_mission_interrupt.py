"""Ctrl-C during a mission: every agent host stops its robot, every process exits, and the run
folder is complete (records, summary saying it was interrupted)."""
import json
import os
import signal
import time

import pytest

from e2e_helpers import start_mission

pytestmark = pytest.mark.slow


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_ctrl_c_stops_robots_and_processes_and_keeps_records(tmp_path, mas_env):
    run = tmp_path / "run"
    proc = start_mission(run, mas_env, "--completion", "0.95")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (run / "pids.json").exists():
        time.sleep(0.2)
    pids = json.loads((run / "pids.json").read_text())
    time.sleep(3)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 1, out[-2000:]
    assert "interrupted" in out
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"].startswith("interrupted")
    assert (run / "metrics.json").exists() and (run / "trajectories.csv").exists()
    for name, pid in pids.items():
        assert not _alive(pid), f"{name} still running"
    for rid in (1, 2):
        log = (run / "logs" / f"agent_host_{rid}.log").read_text()
        assert "robot stopped" in log, log[-1500:]
