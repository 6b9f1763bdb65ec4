"""Faults during a whole `epuck-mas sim` mission, as a user meets them: a robot whose serial
link hangs up for good is reported dropped; a tool killed with SIGKILL takes every component
with it; a run folder whose disk fills up mid-mission stops the robots (the state server's abort
event), says why, and leaves summary.json in the fallback folder it prints."""
import json
import os
import shutil
import signal
import sys
import time

import pytest

from e2e_helpers import REPO, WALL_DEADLINE, Mission, mission_wall_budget, process_alive

sys.path.insert(0, os.path.join(REPO, "host", "state_server", "tests"))
from smalldisk import fill, small_disk  # noqa: E402

from hil_stub.control import send_command  # noqa: E402
from state_server.records import fallback_dir  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.timeout(mission_wall_budget() + 120)]


def _wait_dead(pids: dict, timeout: float = 60.0) -> list[str]:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        left = [name for name, pid in pids.items() if process_alive(pid)]
        if not left:
            return []
        time.sleep(0.2)
    return left


def _wait_output(mission: Mission, text: str, deadline: float = WALL_DEADLINE) -> None:
    end = time.monotonic() + deadline
    while text not in mission.output():
        assert mission.proc.poll() is None, f"the mission ended: {mission.output()[-3000:]}"
        assert time.monotonic() < end, f"no {text!r} within {deadline} s: {mission.output()[-3000:]}"
        time.sleep(0.2)


def test_robot_whose_pty_hangs_up_for_good_is_in_summary_dropped(tmp_path, mas_env):
    run = tmp_path / "run"
    mission = Mission(run, mas_env, "--completion", "0.95")
    pids = mission.wait_running()
    assert send_command(run / "hil" / "control.sock", "hangup 1 never")["ok"]
    _wait_output(mission, "robot 1 dropped out")
    mission.proc.send_signal(signal.SIGINT)
    rc, out = mission.finish(timeout=WALL_DEADLINE)
    summary = json.loads((run / "summary.json").read_text())
    assert "1" in summary["dropped"] and "serial link down" in summary["dropped"]["1"], summary["dropped"]
    assert "2" not in summary["dropped"]
    assert _wait_dead(pids) == []


def test_tool_killed_with_sigkill_leaves_no_component_running(tmp_path, mas_env):
    mission = Mission(tmp_path / "run", mas_env, "--completion", "0.95")
    pids = mission.wait_running()
    mission.proc.kill()
    mission.finish(timeout=WALL_DEADLINE)
    assert _wait_dead(pids) == [], "components outlived the tool"


def test_disk_full_mid_mission_stops_robots_and_writes_summary_to_the_fallback(tmp_path, mas_env):
    with small_disk(tmp_path / "disk", "16m") as disk:
        run = disk / "run"
        fb = fallback_dir(run)
        try:
            mission = Mission(run, mas_env, "--completion", "0.95")
            pids = mission.wait_running()
            fill(disk)
            rc, out = mission.finish(timeout=WALL_DEADLINE)
            assert rc == 1, out[-3000:]
            assert "mission aborted: disk error: No space left on device" in out, out[-3000:]
            assert f"summary written to {fb / 'summary.json'}" in out, out[-3000:]
            summary = json.loads((fb / "summary.json").read_text())
            assert summary["result"].startswith("aborted: disk error: No space left on device")
            assert summary["metrics"]["exit_reason"] == "disk_error"       # the server's, from the fallback
            assert _wait_dead(pids) == []
        finally:
            shutil.rmtree(fb, ignore_errors=True)


def test_second_ctrl_c_during_shutdown_still_stops_everything_and_writes_the_summary(tmp_path, mas_env):
    run = tmp_path / "run"
    mission = Mission(run, mas_env, "--completion", "0.95")
    pids = mission.wait_running()
    mission.proc.send_signal(signal.SIGINT)
    time.sleep(0.5)
    for _ in range(3):                               # impatient operator, while components stop
        mission.proc.send_signal(signal.SIGINT)
        mission.proc.send_signal(signal.SIGTERM)
        time.sleep(0.3)
    rc, out = mission.finish(timeout=WALL_DEADLINE)
    assert rc == 1 and "Traceback" not in out, out[-3000:]
    assert json.loads((run / "summary.json").read_text())["result"].startswith("interrupted")
    assert _wait_dead(pids) == []
