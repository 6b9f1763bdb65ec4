"""Observations an agent host publishes while the state server is down (issue 14's soak: robot
3's seqs 68-71, ~2 mission s after the kill, reached no one while put() succeeded) are not lost:
the state server acknowledges what it applied and journaled (protocol/bus.md, ack/obs), and the
agent host publishes again what stays unacknowledged, so the restarted server applies them."""
import json
import os
import signal
import threading

import pytest

from e2e_helpers import WALL_DEADLINE, Mission, mission_wall_budget

from hil_stub.control import send_command
from mas_protocol import bus, zsession

pytestmark = [pytest.mark.slow, pytest.mark.timeout(mission_wall_budget() + 120)]


class Watch:
    """Robot 1's observations (epoch, seq) and the state server's acknowledgements of them."""

    def __init__(self, endpoint: str):
        self.seen: list[tuple[int, int]] = []
        self.acks: list[bus.ObsAck] = []
        self.lock = threading.Lock()
        self.session = zsession.open_client(endpoint)
        self.subs = [self.session.declare_subscriber(bus.key_obs("mas", 1), self._obs),
                     self.session.declare_subscriber(bus.key_obs_ack("mas", 1), self._ack)]

    def _obs(self, sample):
        m = bus.decode(sample.payload.to_bytes(), "obs")
        with self.lock:
            self.seen.append((m.epoch, m.seq))

    def _ack(self, sample):
        a = bus.decode(sample.payload.to_bytes(), "obs_ack")
        with self.lock:
            self.acks.append(a)

    def last_ack(self):
        with self.lock:
            return self.acks[-1] if self.acks else None

    def close(self):
        for s in self.subs:
            s.undeclare()
        self.session.close()


def _agent_pid(run) -> int:
    return json.loads((run / "pids.json").read_text())["agent_host_1"]


def test_observations_published_while_the_server_is_down_are_not_lost(tmp_path, mas_env):
    run = tmp_path / "run"
    mission = Mission(run, mas_env, "--completion", "0.95")
    pids = mission.wait_running()
    with open(f"/proc/{pids['agent_host_1']}/cmdline", "rb") as f:
        argv = [a.decode() for a in f.read().split(b"\0") if a]
    watch = Watch(argv[argv.index("--connect") + 1])
    server_log = run / "logs" / "state_server.log"
    try:
        # Its front IR sensor reads an obstacle whatever it faces: an observation every step,
        # also while the agent holds its robot for want of a map.
        assert send_command(run / "hil" / "control.sock", "ir_stuck 1 0 3000")["ok"]
        mission.wait_for(lambda: len(watch.seen) >= 5 and watch.last_ack() is not None, "acknowledged observations")
        epoch = watch.seen[0][0]
        # Kill the state server twice: each time the agent host publishes observations nobody
        # receives until it publishes them again (the watch may see those resends first, so the
        # test counts resends on the agent's side, below).
        for attempt in range(2):
            killed_server = watch.last_ack().epoch
            server_pid = json.loads((run / "pids.json").read_text())["state_server"]
            os.kill(server_pid, signal.SIGKILL)
            mission.wait_for(lambda: server_log.read_text(errors="replace").count("state_server ready") >= attempt + 2,
                             "restarted state server")
            with watch.lock:
                newest = max(s for e, s in watch.seen if e == epoch)
            mission.wait_for(lambda: any(e == epoch and s > newest + 2 for e, s in watch.seen),
                             "observations through the restarted state server")
            with watch.lock:
                newest = max(s for e, s in watch.seen if e == epoch)
            # The restarted server acknowledges everything up to the newest: the ones published
            # while it was down were published again and applied.
            mission.wait_for(lambda: (a := watch.last_ack()) is not None and a.epoch != killed_server
                             and a.obs_epoch == epoch and a.next_seq > newest,
                             f"an acknowledgement of seqs 0..{newest}")
    finally:
        watch.close()
        mission.proc.send_signal(signal.SIGINT)
        mission.finish(timeout=WALL_DEADLINE)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["observation_seq_gaps"] == 0, metrics     # no hole left open
    assert "duplicate" not in metrics["rejects"] and "seq_jump" not in metrics["rejects"], metrics["rejects"]
    status = [ln for ln in (run / "logs" / "agent_host_1.log").read_text(errors="replace").splitlines()
              if " obs unacked " in ln]
    assert status, "no status line with the outbox counts"
    resent = int(status[-1].split(" resent ")[1].split()[0])
    given_up = int(status[-1].split(" given up ")[1].split()[0])
    assert resent >= 1 and given_up == 0, status[-1]     # some were lost on the way and resent
