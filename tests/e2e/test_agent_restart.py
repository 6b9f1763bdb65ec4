"""An agent host killed mid-mission and restarted by the tool's supervisor: its new
process starts its sequence numbers at 0 again, and the state server applies its observations
(it used to drop every one as a duplicate, "seq 0 after 114", with observation_seq_gaps 0); one
restarted while its robot's pty is hung up waits for the device instead of exiting."""
import json
import os
import signal
import subprocess
import threading

import pytest

from e2e_helpers import WALL_DEADLINE, Mission, mission_wall_budget

from hil_stub.control import send_command
from mas_protocol import bus, zsession

pytestmark = [pytest.mark.slow, pytest.mark.timeout(mission_wall_budget() + 120)]


def _proc_args(pid: int) -> tuple[list[str], dict[str, str], str]:
    with open(f"/proc/{pid}/cmdline", "rb") as f:
        argv = [a.decode() for a in f.read().split(b"\0") if a]
    with open(f"/proc/{pid}/environ", "rb") as f:
        env = dict(kv.decode().split("=", 1) for kv in f.read().split(b"\0") if b"=" in kv)
    return argv, env, os.readlink(f"/proc/{pid}/cwd")


class ObsLog:
    """Observations of one robot as they cross the bus: (epoch, seq, entries)."""

    def __init__(self, endpoint: str, robot: int):
        self.items: list[tuple[int, int, int]] = []
        self.lock = threading.Lock()
        self.session = zsession.open_client(endpoint)
        self.sub = self.session.declare_subscriber(bus.key_obs("mas", robot), self._on)

    def _on(self, sample):
        m = bus.decode(sample.payload.to_bytes(), "obs")
        with self.lock:
            self.items.append((m.epoch, m.seq, len(m.entries)))

    def entries(self, epoch=None) -> int:
        with self.lock:
            return sum(n for e, _, n in self.items if epoch is None or e == epoch)

    def epochs(self) -> list[int]:
        with self.lock:
            return list(dict.fromkeys(e for e, _, _ in self.items))

    def close(self):
        self.sub.undeclare()
        self.session.close()


def test_restarted_agent_host_observations_are_applied(tmp_path, mas_env):
    run = tmp_path / "run"
    mission = Mission(run, mas_env, "--completion", "0.95")
    pids = mission.wait_running()
    argv, env, cwd = _proc_args(pids["agent_host_1"])
    endpoint = argv[argv.index("--connect") + 1]
    log = ObsLog(endpoint, 1)
    restarted = None
    try:
        # Its front IR sensor reads an obstacle whatever it faces: proximity hits at once, so the
        # test need not wait for the robot to reach a wall (both incarnations see it).
        assert send_command(run / "hil" / "control.sock", "ir_stuck 1 0 3000")["ok"]
        mission.wait_for(lambda: log.entries() >= 5, "observations from agent 1")
        first = log.epochs()[0]
        os.kill(pids["agent_host_1"], signal.SIGKILL)
        # The tool's supervisor starts it again (same command, a new process: a new epoch).
        mission.wait_for(lambda: "agent_host_1 back after" in mission.output(), "restarted agent host")
        mission.wait_for(lambda: len(log.epochs()) == 2 and log.entries(log.epochs()[1]) >= 10,
                         "observations from the restarted agent host")
        second = log.epochs()[1]
        assert second != first
        with log.lock:
            assert min(s for e, s, _ in log.items if e == second) < 50   # it did start again near 0
    finally:
        log.close()
        mission.proc.send_signal(signal.SIGINT)
        mission.finish(timeout=WALL_DEADLINE)
        if restarted is not None:
            restarted.send_signal(signal.SIGTERM)
            try:
                restarted.wait(timeout=30)
            except subprocess.TimeoutExpired:
                restarted.kill()
                restarted.wait()
    metrics = json.loads((run / "metrics.json").read_text())
    rejects = metrics["rejects"]
    assert "duplicate" not in rejects and "seq_jump" not in rejects, rejects
    # Real robots' poses and observations pass the state server's plausibility checks.
    assert "implausible_pose" not in rejects and "implausible_range" not in rejects, rejects
    assert metrics["observation_sender_restarts"] == 1, metrics
    r1 = metrics["robots"]["1"]
    applied = r1["server_prox_entries"] + r1["server_camera_entries"]
    # Everything this test saw on the bus reached the map, but what the server rejects entry by
    # entry (out of the arena or out of reach); the agent sent at least what the test saw.
    entry_rejects = sum(rejects.get(k, 0) for k in ("out_of_arena", "implausible_range"))
    assert applied >= log.entries() - entry_rejects, (applied, log.entries(), rejects)


def test_agent_host_restarted_while_its_pty_is_hung_up_waits_and_its_absence_is_recorded(tmp_path, mas_env):
    """What broke (issue 14's soak): an agent host restarted while its robot's pty was hung up
    exited at once ("cannot open"), used up its 3 restarts and the robot was gone for the rest of
    the mission. It now waits for the device, the tool takes it as up, the robot's absence is
    still in summary.json's dropped, and the agent host connects to its robot once the pty is
    back (the robot stays dropped from this run: the tool's robot-dropped event stops it)."""
    run = tmp_path / "run"
    mission = Mission(run, mas_env, "--completion", "0.95")
    pids = mission.wait_running()
    agent_log = run / "logs" / "agent_host_1.log"
    try:
        # 20 mission s without the pty: longer than the tool's 15 s link-loss bound (dropped).
        assert send_command(run / "hil" / "control.sock", "hangup 1 20")["ok"]
        os.kill(pids["agent_host_1"], signal.SIGKILL)
        mission.wait_for(lambda: "agent_host_1 up again" in mission.output() and "waiting for its device" in mission.output(),
                         "the restarted agent host waiting for its device")
        mission.wait_for(lambda: "robot 1 dropped out: serial link down" in mission.output(), "robot 1 reported absent")
        mission.wait_for(lambda: "is there after" in agent_log.read_text(errors="replace")
                         and agent_log.read_text(errors="replace").count(" ready: ") == 2,
                         "the agent host connecting to the pty that came back")
        mission.wait_for(lambda: "robot 1: link back at mission" in mission.output(), "the tool seeing robot 1's link back")
        assert "agent_host_1 exited" not in mission.output().split("restarting it")[-1]   # no second restart
    finally:
        mission.proc.send_signal(signal.SIGINT)
        mission.finish(timeout=WALL_DEADLINE)
    summary = json.loads((run / "summary.json").read_text())
    assert "serial link down" in summary["dropped"]["1"] and "link back at mission" in summary["dropped"]["1"], summary
    [rec] = [r for r in summary["restarts"] if r["component"] == "agent_host_1"]
    assert rec["waiting"] == "its device" and rec["recovery_s"] is not None, rec
