"""Faults during a whole `epuck-mas sim` mission, as a user meets them: a robot whose serial
link hangs up for good is reported dropped; a tool killed with SIGKILL takes every component
with it; a run folder whose disk fills up mid-mission stops the robots (the state server's abort
event), says why, and leaves summary.json in the fallback folder it prints; a state server that
dies is restarted while the robots stand still; a link whose bytes were corrupted heals."""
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

# The restart bound the README states (wall seconds from the death to the new state server's
# ready line: 2 s for the tool to notice and start it, plus a start-up on a loaded machine), and
# how long an agent host waits for a silent state server before it holds its robot.
RESTART_BOUND_S = 30.0
SERVER_SILENCE_S = 3.0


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


def _robot_states(control_sock) -> tuple[float, dict[int, tuple[float, float, list]]] | None:
    try:
        st = send_command(control_sock, "status")
    except OSError:
        return None
    return st["sim_time"], {r["id"]: (r["x"], r["z"], r["speeds"]) for r in st["robots"]}


def test_state_server_hung_then_killed_is_restarted_from_its_journal_robots_held_meanwhile(tmp_path, mas_env):
    """Issue 14: the state server was a single point of failure. It hangs (SIGSTOP), then dies
    (SIGKILL): the agents notice the silence (SERVER_SILENCE_S of mission time without a map)
    and hold their robots, which stand still until it is back; the tool restarts it from its
    journal (summary.json records the restart and the time it took, within the bound the README
    states); the mission completes."""
    run = tmp_path / "run"
    mission = Mission(run, mas_env, "--completion", "0.45")
    pids = mission.wait_running()
    sock = run / "hil" / "control.sock"
    log = run / "logs" / "state_server.log"
    time.sleep(3.0)                                   # let the robots drive and map a little
    stopped_at = _robot_states(sock)[0]
    os.kill(pids["state_server"], signal.SIGSTOP)
    down: list = []                                   # robot states until the new one is ready
    end = time.monotonic() + WALL_DEADLINE
    killed = False
    try:
        while log.read_text(errors="replace").count("state_server ready") < 2:
            assert mission.proc.poll() is None, f"the mission ended: {mission.output()[-3000:]}"
            assert time.monotonic() < end, f"no restart within {WALL_DEADLINE} s: {mission.output()[-3000:]}"
            s = _robot_states(sock)
            if s:
                down.append(s)
                if not killed and s[0] >= stopped_at + SERVER_SILENCE_S + 2.0:
                    os.kill(pids["state_server"], signal.SIGKILL)
                    killed = True
            time.sleep(0.05)
    finally:
        if not killed:
            os.kill(pids["state_server"], signal.SIGKILL)
    rc, out = mission.finish()
    assert rc == 0 and "mission completed" in out, out[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"] == "completed"
    [r] = summary["restarts"]
    assert r["component"] == "state_server" and r["exit_status"] == -signal.SIGKILL, r
    assert r["recovery_s"] is not None and r["recovery_s"] <= RESTART_BOUND_S, r
    # Standing still once the agents' bound had passed, until the new state server was ready.
    held = [(t, robots) for t, robots in down if t >= stopped_at + SERVER_SILENCE_S + 0.5]
    assert len(held) >= 3, f"too few samples while the state server was away: {down}"
    t0, first = held[0]
    for t, robots in held:
        for rid, (x, z, speeds) in robots.items():
            x0, z0, _ = first[rid]
            assert abs(x - x0) + abs(z - z0) < 0.5, f"robot {rid} moved {x0, z0} -> {x, z} at sim {t:.1f} s"
            assert list(speeds) == [0, 0], f"robot {rid} speeds {speeds} at sim {t:.1f} s (away from {stopped_at:.1f})"
    for rid in (1, 2):                                # they noticed, and went on
        agent_log = (run / "logs" / f"agent_host_{rid}.log").read_text(errors="replace")
        assert "no map from the state server" in agent_log and "resuming" in agent_log, agent_log[-2000:]
    pids.update(json.loads((run / "pids.json").read_text()))    # the new state server too
    assert _wait_dead(pids) == []
