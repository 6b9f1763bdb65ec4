"""The observation sequence state across a state-server restart from its journal, fed sample by
sample without a bus. What broke in the soak: after one forged observation with the real epoch
and seq + 999, the checkpoint kept only the forged seq, so the resumed server rejected the real
ones behind it as duplicates until three re-anchored it (49 of 4005 real observations lost);
and a forged fresh epoch reset a running robot's sequence state."""
from __future__ import annotations

import json

import pytest
from mas_protocol import bus

from state_server import config
from state_server.service import ServerOptions, StateServer


class FakeClock:
    """Mission time the test sets (only now() is used without run())."""
    scale, origin = 1.0, 0.0

    def __init__(self):
        self.t = 100.0

    def now(self) -> float:
        return self.t




class _Sample:
    def __init__(self, key: str, payload: bytes):
        self.key_expr = key
        self._b = payload
        self.payload = self

    def to_bytes(self) -> bytes:
        return self._b


def _server(run, clock, **records) -> StateServer:
    cfg = config.from_dict({"records": {"report_final": False, "mcap": False,
                                        "checkpoint_every_steps": 0, **records},
                            "server": {"start_on": "ready"}})
    return StateServer(cfg, ServerOptions(run_dir=run, robots={2}), clock=clock)


def _crash(srv: StateServer) -> None:
    """As far as the run folder knows, a SIGKILL: what was queued is on disk, nothing else."""
    assert srv.recorder.drain(10)
    srv.recorder.close(timeout=1.0)


def _obs(srv: StateServer, clock: FakeClock, seq: int, epoch: int = 0x5EA1, x: float = 10.5) -> None:
    clock.t += 0.2
    m = bus.Observation(2, seq, clock.t, [bus.ObsEntry(bus.SENSOR_PROX, 0, x, 20.5 + seq % 50)], epoch)
    srv._on_obs(_Sample("mas/obs/2", m.encode()))


def _applied(srv: StateServer) -> int:
    """Observations accepted into the engine (stepped or still pending)."""
    d = srv.engine.detections.get(2)
    return (0 if d is None else d.prox) + sum(len(p.entries) for p in srv.engine.pending)


@pytest.mark.parametrize("checkpointed", [True, False], ids=["from_checkpoint", "from_log"])
def test_forged_jump_then_server_restart_loses_no_real_observation(tmp_path, checkpointed):
    clock = FakeClock()
    srv = _server(tmp_path / "run", clock)
    for s in range(10):
        _obs(srv, clock, s)
    _obs(srv, clock, 9 + 999, x=60.5)                  # forged: the real epoch, a little ahead
    _obs(srv, clock, 10)                               # the real one goes on, late into a hole
    if checkpointed:
        srv.do_step(clock.now())
        srv.jfeed.checkpoint(srv.engine.state_arrays(), srv._checkpoint_meta())
    _crash(srv)
    srv = _server(tmp_path / "run", clock)
    assert _applied(srv) == 12
    for s in range(11, 1100):                          # every real one, 1008 too
        _obs(srv, clock, s)
    assert _applied(srv) == 12 + 1089
    assert "duplicate" not in srv.rejects.snapshot(), srv.rejects.snapshot()
    assert (srv.obs_gaps, srv._obs_count("reverts")) == (0, 1)
    srv.close()


def test_a_resumed_server_does_not_inherit_an_undone_forged_jump(tmp_path):
    clock = FakeClock()
    srv = _server(tmp_path / "run", clock)
    for s in range(5):
        _obs(srv, clock, s)
    _obs(srv, clock, 4 + 999, x=60.5)
    for s in range(5, 9):
        _obs(srv, clock, s)
    srv.do_step(clock.now())
    srv.jfeed.checkpoint(srv.engine.state_arrays(), srv._checkpoint_meta())
    _crash(srv)
    st = json.loads(str(__import__("numpy").load(tmp_path / "run" / "journal" / "checkpoint.npz")["meta"]))
    assert st["obs_seq"]["2"]["last"] == 8 and "holes" not in st["obs_seq"]["2"]
    srv = _server(tmp_path / "run", clock)
    for s in range(9, 20):
        _obs(srv, clock, s)
    assert _applied(srv) == 21 and srv.obs_gaps == 0
    srv.close()


def test_forged_fresh_epoch_is_rejected_while_the_robot_is_live(tmp_path):
    clock = FakeClock()
    srv = _server(tmp_path / "run", clock)
    for s in range(5):
        _obs(srv, clock, s)
    _obs(srv, clock, 12345, epoch=0xF0F0F0F0, x=60.5)  # 0.2 s after the real one
    for s in range(5, 10):
        _obs(srv, clock, s)
    assert srv.rejects.snapshot() == {"epoch_conflict": 1}
    assert (srv.obs_restarts, _applied(srv)) == (0, 10)
    clock.t += 5.0                                     # the agent host restarted
    for s in range(3):
        _obs(srv, clock, s, epoch=0xA0A0)
    _obs(srv, clock, 10)                               # a late one of the old incarnation
    assert (srv.obs_restarts, _applied(srv)) == (1, 13)
    assert srv.rejects.snapshot() == {"epoch_conflict": 1, "stale_epoch": 1}
    m = srv.write_metrics(clock.now())
    assert (m["observation_epoch_conflicts"], m["observation_epoch_stale"]) == (1, 1)
    srv.close()


@pytest.mark.parametrize("checkpointed", [True, False], ids=["from_checkpoint", "from_metrics"])
def test_reject_counts_survive_a_server_restart(tmp_path, checkpointed):
    """What broke: metrics.json's rejects started from zero with each server process."""
    clock = FakeClock()
    srv = _server(tmp_path / "run", clock)
    for s in (0, 1, 1, 1):
        _obs(srv, clock, s)                            # the repeats are other payloads: ...
    _obs(srv, clock, 1, x=10.5)                        # ... 1 collision, then duplicates
    srv.do_step(clock.now())
    if checkpointed:
        srv.jfeed.checkpoint(srv.engine.state_arrays(), srv._checkpoint_meta())
    srv.write_metrics(clock.now())
    before = srv.reject_counts()
    assert before.get("duplicate", 0) >= 1
    _crash(srv)
    srv = _server(tmp_path / "run", clock)
    # (A repeat of seq 1 now could be the agent host publishing it again, unacknowledged:
    # dropped as a resend, not a reject. A far jump is one.)
    _obs(srv, clock, 2)
    _obs(srv, clock, 2 + 5000)
    want = {**before, "seq_jump": before.get("seq_jump", 0) + 1}
    assert srv.reject_counts() == want
    srv.close()
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["rejects"] == want


def test_a_fresh_run_does_not_take_a_stray_metrics_json_for_its_own(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.json").write_text(json.dumps({"rejects": {"duplicate": 7}}))
    srv = _server(tmp_path / "run", FakeClock())
    assert srv.reject_counts() == {}
    srv.close()
