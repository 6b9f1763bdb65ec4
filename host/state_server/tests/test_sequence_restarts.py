"""Sequence numbers that survive restarts, and physically impossible input, over a real Zenoh
session. What broke: a restarted agent host (seq 0 again) lost every observation as a
duplicate, one forged seq + 999 did the same to a running agent, the map seq went backwards
after a server restart (674 after 700), forged far-away camera targets raised "explored", and
a forged fresh epoch reset a running robot's sequence state."""
from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest
from mas_protocol import bus
from state_server import config
from state_server.service import MAP_SEQ_RESERVE, ServerOptions, StateServer

from zbus import Client, wait_for


def _cfg(**server):
    return config.from_dict({"records": {"report_final": False, "mcap": False},
                             "server": {"start_on": "ready", **server}})


def _applied(srv, rid) -> int:
    with srv._lock:
        d = srv.engine.detections.get(rid)
        return 0 if d is None else d.prox + d.camera + d.free


@pytest.fixture
def served(live_server, endpoint):
    """start(**server config) -> a live server for robots 1 to 3 and a client on its bus."""
    clients = []

    def start(**server):
        srv = live_server(cfg=_cfg(**server), robots={1, 2, 3}).server
        clients.append(Client(endpoint))
        return srv, clients[-1]
    yield start
    for c in clients:
        c.close()


class Restartable:
    """A server on one run folder that a test crashes and starts again, and a client."""

    def __init__(self, endpoint: str, run: Path):
        self.endpoint, self.run = endpoint, run
        self.srv: StateServer | None = None
        self.thread: threading.Thread | None = None
        self.client: Client | None = None

    def start(self) -> StateServer:
        self.srv = StateServer(_cfg(map_rate_hz=50.0), ServerOptions(endpoint=self.endpoint,
                                                                     run_dir=self.run))
        self.srv.open()
        self.thread = threading.Thread(target=self.srv.run, daemon=True)
        self.thread.start()
        if self.client is None:
            self.client = Client(self.endpoint)
        return self.srv

    def crash(self) -> None:
        """A crash as far as the run folder knows: no final checkpoint, no close()."""
        self.srv.stop("crash")
        self.thread.join(timeout=10)
        self.srv.recorder.drain(10)
        self.srv.session.close()
        self.srv = None

    def stop(self) -> None:
        if self.srv is not None:
            self.srv.stop("test")
            self.thread.join(timeout=10)
            self.srv.close()
            self.srv = None


@pytest.fixture
def restartable(tmp_path, endpoint):
    r = Restartable(endpoint, tmp_path / "run")
    yield r
    if r.client is not None:
        r.client.close()
    r.stop()


def _map_epochs_seqs(c: Client, got: list):
    def on(s):
        m = bus.decode(s.payload.to_bytes(), "map")
        got.append((m.epoch, m.seq))
    return c.s.declare_subscriber("mas/map", on)


def test_restarted_agent_observations_are_not_dropped(served):
    srv, c = served(epoch_takeover_s=0.3)
    first, second = 0x1111, 0x2222
    for s in range(115):
        c.obs(2, (10.5 + s % 50, 20.5), seq=s, epoch=first)
    assert wait_for(lambda: _applied(srv, 2) == 115, timeout=10), _applied(srv, 2)
    time.sleep(0.5)                               # a restart takes longer than epoch_takeover_s
    for s in range(108):                          # restarted: seq 0 after 114
        c.obs(2, (10.5 + s % 50, 40.5), seq=s, epoch=second)
    assert wait_for(lambda: _applied(srv, 2) == 223, timeout=10), _applied(srv, 2)
    assert srv.rejects.snapshot() == {}
    assert (srv.obs_restarts, srv.obs_gaps, srv.obs_seq_jumps) == (1, 0, 0)


def test_forged_sequence_jump_does_not_freeze_receiver(served):
    srv, c = served()
    for s in range(10):
        c.obs(2, (10.5, 20.5 + s), seq=s)
    c.obs(2, (60.5, 60.5), seq=9 + 999)                 # forged, a little ahead
    c.obs(2, (61.5, 61.5), seq=9 + 2_000_000)           # forged, far ahead
    for s in range(10, 1020):                           # the real agent goes on
        c.obs(2, (10.5 + s % 100, 100.5), seq=s)
    assert wait_for(lambda: _applied(srv, 2) == 10 + 1 + 1010, timeout=20), _applied(srv, 2)
    assert srv.rejects.snapshot() == {"seq_jump": 1}
    assert srv.obs_gaps == 0                           # the forged step's holes all filled


def test_forged_fresh_epoch_does_not_reset_a_running_robot(served):
    srv, c = served(epoch_takeover_s=30.0)          # live however slow the machine
    for s in range(20):
        c.obs(2, (10.5 + s, 20.5), seq=s, epoch=0x1111)
        if s == 9:
            c.obs(2, (60.5, 60.5), seq=77, epoch=0xBAD)  # forged, while the robot is live
    assert wait_for(lambda: _applied(srv, 2) == 20, timeout=10), _applied(srv, 2)
    assert srv.rejects.snapshot() == {"epoch_conflict": 1}
    assert (srv.obs_restarts, srv.obs_gaps) == (0, 0)


def test_map_sequence_never_goes_backwards_after_restart(restartable):
    srv = restartable.start()
    c = restartable.client
    got: list[tuple[int, int]] = []
    sub = _map_epochs_seqs(c, got)
    assert wait_for(lambda: len(got) >= 20, timeout=10)
    before_epoch = srv.epoch
    restartable.crash()
    last_before = max(seq for e, seq in got if e == before_epoch)
    n_before = len(got)
    srv = restartable.start()
    assert srv.epoch != before_epoch
    assert wait_for(lambda: len(got) >= n_before + 10, timeout=15)
    after = list(got[n_before:])
    assert all(e == srv.epoch for e, _ in after)
    seqs = [s for _, s in after]
    assert seqs[0] > last_before and seqs == sorted(seqs), (last_before, seqs[:5])
    assert seqs[0] - last_before < 2 * MAP_SEQ_RESERVE   # a bounded step, not a wrap
    m = c.get_map()
    assert m.epoch == srv.epoch and m.seq >= seqs[-1]
    sub.undeclare()


def test_impossible_target_observation_is_rejected(served):
    srv, c = served()
    c.pose(2, 30.0, 30.0)
    assert wait_for(lambda: 2 in srv.engine.poses)
    # A camera target 180 cm away (the camera sees ~120 cm), a proximity hit 40 cm away
    # (the IR reaches ~8 cm), and two possible ones.
    c.obs(2, (100.5, 200.5), sensor=bus.SENSOR_CAMERA)
    c.obs(2, (30.5, 70.5), sensor=bus.SENSOR_PROX)
    c.obs(2, (30.5, 110.5), sensor=bus.SENSOR_CAMERA)
    c.obs(2, (35.5, 30.5), sensor=bus.SENSOR_PROX)
    assert wait_for(lambda: srv.rejects.snapshot().get("implausible_range") == 2), \
        srv.rejects.snapshot()
    assert wait_for(lambda: _applied(srv, 2) == 2, timeout=5), _applied(srv, 2)
    assert srv.engine.grid.p[100, 200] == 0.5 and srv.engine.grid.p[30, 70] == 0.5
    # A stamp far in the past or the future does not widen the bound.
    c.obs(2, (100.5, 200.5), sensor=bus.SENSOR_CAMERA, stamp=time.time() - 3600)
    c.obs(2, (100.5, 200.5), sensor=bus.SENSOR_CAMERA, stamp=time.time() + 3600)
    assert wait_for(lambda: srv.rejects.snapshot().get("implausible_range") == 4)


def test_pose_jump_beyond_robot_speed_is_rejected(served):
    srv, c = served()
    c.pose(1, 30.0, 30.0)
    assert wait_for(lambda: 1 in srv.engine.poses)
    c.pose(1, 100.0, 200.0)                          # 180 cm at once: a forged pose
    c.pose(1, 30.5, 30.0)                            # the real robot goes on
    assert wait_for(lambda: srv.engine.poses[1].x == 30.5)
    assert srv.rejects.snapshot() == {"implausible_pose": 1}
    # A robot really carried elsewhere is accepted again after a few consistent poses.
    for k in range(5):
        c.pose(1, 90.0 + 0.1 * k, 200.0)
    assert wait_for(lambda: abs(srv.engine.poses[1].x - 90.4) < 1e-3)
    assert srv.plausible.pose_resyncs == 1


def test_old_version_observation_is_rejected_and_counted(served):
    srv, c = served()
    v1 = b"O\x01\x02\x00" + (3).to_bytes(4, "little") + bytes(8)
    c.put("mas/obs/2", v1)
    assert wait_for(lambda: srv.rejects.snapshot() == {"bad_version": 1})


def test_observation_seq_state_survives_a_server_restart(restartable):
    """The agent keeps its epoch across a server restart: its next observations are applied
    (not taken for a restart or duplicates). One that moved further on than a forged jump could
    (here 5000 ahead) is re-anchored after three, and the resends of the two refused before it
    (an agent host resends what no acknowledgement covered) are applied late."""
    srv = restartable.start()
    c = restartable.client
    got: list[tuple[int, int]] = []
    sub = _map_epochs_seqs(c, got)
    for s in range(5):
        c.obs(3, (10.5, 10.5 + s), seq=s, epoch=77)
    assert wait_for(lambda: _applied(srv, 3) == 5)
    restartable.crash()
    srv = restartable.start()
    assert wait_for(lambda: any(e == srv.epoch for e, _ in got), timeout=15)   # reconnected
    for s in range(5000, 5003):                     # sent while the server was down
        c.obs(3, (20.5, 10.5 + s % 50), seq=s, epoch=77)
    assert wait_for(lambda: _applied(srv, 3) == 5 + 1, timeout=10), _applied(srv, 3)
    for s in range(5000, 5002):                     # the agent's resends
        c.obs(3, (20.5, 10.5 + s % 50), seq=s, epoch=77)
    assert wait_for(lambda: _applied(srv, 3) == 5 + 3, timeout=10), _applied(srv, 3)
    assert (srv.obs_gaps, srv.obs_restarts) == (0, 0)
    sub.undeclare()
    restartable.stop()
    m = json.loads((restartable.run / "metrics.json").read_text())
    assert m["observation_seq_gaps"] == 0 and m["observation_seq_resyncs"] == 1


def _acks(c: Client, rid: int, got: list):
    return c.s.declare_subscriber(bus.key_obs_ack("mas", rid),
                                  lambda s: got.append(bus.decode(s.payload.to_bytes(), "obs_ack")))


def _acked(got: list, epoch: int, seqs) -> bool:
    return bool(got) and all(got[-1].covers(epoch, s) for s in seqs)


def test_observations_published_while_the_server_is_down_are_not_lost(restartable):
    """What broke: robot 3's seqs 68-71, published while the server was down, reached no one
    (the put succeeded) and were lost. The server now acknowledges what it applied and
    journaled; what the acknowledgement does not cover the agent host publishes again, the
    same bytes."""
    srv = restartable.start()
    c = restartable.client
    got: list = []
    sub = _acks(c, 3, got)
    e = 0xA9E7
    sent = {s: bus.Observation(3, s, 1000.0 + s, [bus.ObsEntry(bus.SENSOR_PROX, 0, 10.5 + s % 50,
                                                               20.5 + s // 50)], e).encode()
            for s in range(80)}
    key = bus.key_obs("mas", 3)
    for s in range(68):
        c.put(key, sent[s])
    assert wait_for(lambda: _acked(got, e, range(68)), timeout=10), got[-1:]
    assert got[-1].next_seq == 68 and got[-1].epoch == srv.epoch
    restartable.crash()
    for s in range(68, 72):                    # nobody there: the puts succeed, nothing arrives
        c.put(key, sent[s])
    srv = restartable.start()
    # The resumed server acknowledges from its journal; once that reaches us, we are linked.
    assert wait_for(lambda: got[-1].epoch == srv.epoch, timeout=10)
    for s in range(72, 80):
        c.put(key, sent[s])
    assert wait_for(lambda: _acked(got, e, range(72, 80)), timeout=10), got[-1:]
    assert got[-1].next_seq == 68 and not any(got[-1].covers(e, s) for s in range(68, 72))
    for s in range(60, 72):                    # unacknowledged: published again, with 60-67
        c.put(key, sent[s])
    assert wait_for(lambda: _acked(got, e, range(80)) and got[-1].next_seq == 80, timeout=10)
    assert _applied(srv, 3) == 80              # each once: the journal's 68 and 12 since
    assert srv.obs_resends_applied == 8 and srv.rejects.snapshot() == {}
    assert srv.obs_gaps == 0
    sub.undeclare()


def test_observations_of_a_new_agent_epoch_sent_while_the_server_was_down_are_taken_late(served):
    srv, c = served()
    got: list = []
    sub = _acks(c, 2, got)
    for s in range(4, 10):                     # the server first sees the new epoch at seq 4
        c.obs(2, (10.5 + s, 20.5), seq=s, epoch=0xB0B)
    assert wait_for(lambda: _acked(got, 0xB0B, range(4, 10)), timeout=10)
    assert got[-1].next_seq == 0 and srv.obs_gaps == 4
    for s in range(4):
        c.obs(2, (10.5 + s, 20.5), seq=s, epoch=0xB0B)
    assert wait_for(lambda: got[-1].next_seq == 10, timeout=10), got[-1]
    assert _applied(srv, 2) == 10 and srv.obs_gaps == 0 and srv.rejects.snapshot() == {}
    sub.undeclare()
