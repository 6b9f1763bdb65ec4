"""Sequence numbers that survive restarts, and physically impossible input, over a real Zenoh
session. What broke: a restarted agent host (seq 0 again) lost every observation as a
duplicate, one forged seq + 999 did the same to a running agent, the map seq went backwards
after a server restart (674 after 700), and forged far-away camera targets raised "explored"."""
from __future__ import annotations

import json
import threading
import time
from pathlib import Path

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


def test_restarted_agent_observations_are_not_dropped(live_server, endpoint):
    srv = live_server(cfg=_cfg(), robots={2}).server
    c = Client(endpoint)
    try:
        first, second = 0x1111, 0x2222
        for s in range(115):
            c.obs(2, (10.5 + s % 50, 20.5), seq=s, epoch=first)
        assert wait_for(lambda: _applied(srv, 2) == 115, timeout=10), _applied(srv, 2)
        for s in range(108):                          # restarted: seq 0 after 114
            c.obs(2, (10.5 + s % 50, 40.5), seq=s, epoch=second)
        assert wait_for(lambda: _applied(srv, 2) == 223, timeout=10), _applied(srv, 2)
        assert "duplicate" not in srv.rejects.snapshot()
        assert (srv.obs_restarts, srv.obs_gaps, srv.obs_seq_jumps) == (1, 0, 0)
    finally:
        c.close()


def test_forged_sequence_jump_does_not_freeze_receiver(live_server, endpoint):
    srv = live_server(cfg=_cfg(), robots={2}).server
    c = Client(endpoint)
    try:
        for s in range(10):
            c.obs(2, (10.5, 20.5 + s), seq=s)
        c.obs(2, (60.5, 60.5), seq=9 + 999)                 # forged, a little ahead
        c.obs(2, (61.5, 61.5), seq=9 + 2_000_000)           # forged, far ahead
        for s in range(10, 1020):                           # the real agent goes on
            c.obs(2, (10.5 + s % 100, 100.5), seq=s)
        assert wait_for(lambda: _applied(srv, 2) == 10 + 1 + 1010, timeout=20), _applied(srv, 2)
        assert srv.rejects.snapshot() == {"seq_jump": 1}
        assert srv.obs_gaps == 0                           # the forged step's holes all filled
    finally:
        c.close()


def _hard_stop(srv: StateServer, thread: threading.Thread) -> None:
    """A crash as far as the run folder knows: no final checkpoint, no close()."""
    srv.stop("crash")
    thread.join(timeout=10)
    srv.recorder.drain(10)
    srv.session.close()


def _serve(endpoint, run_dir):
    srv = StateServer(_cfg(map_rate_hz=50.0), ServerOptions(endpoint=endpoint, run_dir=run_dir))
    srv.open()
    t = threading.Thread(target=srv.run, daemon=True)
    t.start()
    return srv, t


def test_map_sequence_never_goes_backwards_after_restart(tmp_path, endpoint):
    run = Path(tmp_path / "run")
    srv, t = _serve(endpoint, run)
    c = Client(endpoint)
    got: list[tuple[int, int]] = []
    sub = c.s.declare_subscriber("mas/map", lambda s: got.append(
        (bus.decode(s.payload.to_bytes(), "map").epoch, bus.decode(s.payload.to_bytes(), "map").seq)))
    try:
        assert wait_for(lambda: len(got) >= 20, timeout=10)
        before_epoch = srv.epoch
        _hard_stop(srv, t)
        last_before = max(seq for e, seq in got if e == before_epoch)
        n_before = len(got)
        srv, t = _serve(endpoint, run)
        assert srv.epoch != before_epoch
        assert wait_for(lambda: len(got) >= n_before + 10, timeout=15)
        after = [(e, s) for e, s in got[n_before:]]
        assert all(e == srv.epoch for e, _ in after)
        seqs = [s for _, s in after]
        assert seqs[0] > last_before and seqs == sorted(seqs), (last_before, seqs[:5])
        assert seqs[0] - last_before < 2 * MAP_SEQ_RESERVE   # a bounded step, not a wrap
        m = c.get_map()
        assert m.epoch == srv.epoch and m.seq >= seqs[-1]
    finally:
        sub.undeclare()
        c.close()
        srv.stop("test")
        t.join(timeout=10)
        srv.close()


def test_impossible_target_observation_is_rejected(live_server, endpoint):
    srv = live_server(cfg=_cfg(), robots={2}).server
    c = Client(endpoint)
    try:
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
    finally:
        c.close()


def test_pose_jump_beyond_robot_speed_is_rejected(live_server, endpoint):
    srv = live_server(cfg=_cfg(), robots={1}).server
    c = Client(endpoint)
    try:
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
    finally:
        c.close()


def test_old_version_observation_is_rejected_and_counted(live_server, endpoint):
    srv = live_server(cfg=_cfg(), robots={2}).server
    c = Client(endpoint)
    try:
        v1 = b"O\x01\x02\x00" + (3).to_bytes(4, "little") + bytes(8)
        c.put("mas/obs/2", v1)
        assert wait_for(lambda: srv.rejects.snapshot() == {"bad_version": 1})
    finally:
        c.close()


def test_observation_seq_state_survives_a_server_restart(tmp_path, endpoint):
    """The agent keeps its epoch across a server restart: what it sent meanwhile is counted as
    gaps, and its next observations are applied (not taken for a restart or duplicates)."""
    run = Path(tmp_path / "run")
    srv, t = _serve(endpoint, run)
    c = Client(endpoint)
    epochs: set[int] = set()
    sub = c.s.declare_subscriber("mas/map", lambda s: epochs.add(
        bus.decode(s.payload.to_bytes(), "map").epoch))
    try:
        for s in range(5):
            c.obs(3, (10.5, 10.5 + s), seq=s, epoch=77)
        assert wait_for(lambda: _applied(srv, 3) == 5)
        _hard_stop(srv, t)
        srv, t = _serve(endpoint, run)
        assert wait_for(lambda: srv.epoch in epochs, timeout=15)   # the client has reconnected
        for s in range(5000, 5003):                     # sent while the server was down
            c.obs(3, (20.5, 10.5 + s % 50), seq=s, epoch=77)
        assert wait_for(lambda: _applied(srv, 3) == 5 + 3, timeout=10), _applied(srv, 3)
        assert (srv.obs_gaps, srv.obs_restarts) == (4995, 0)
    finally:
        sub.undeclare()
        c.close()
        srv.stop("test")
        t.join(timeout=10)
        srv.close()
    m = json.loads((run / "metrics.json").read_text())
    assert m["observation_seq_gaps"] == 4995
