"""Journal recovery in-process: checkpoint + log replay gives the identical engine, a torn tail
is cut, accepted-but-unstepped observations survive."""
import numpy as np
from mas_protocol import bus

from state_server.engine import MapEngine
from state_server.journal import Journal
from state_server.update import SENSOR_CAMERA, SENSOR_PROX


def obs(rid, seq, *xz, sensor=SENSOR_PROX):
    return bus.Observation(rid, seq, 0.0, [bus.ObsEntry(sensor, 0, x, z) for x, z in xz]).encode()


def drive(engine, journal, steps, start=0):
    """Feed the engine and the journal the same inputs, as the service does."""
    for k in range(start, start + steps):
        payload = obs(1, k, (10 + k % 50, 30.0), sensor=SENSOR_CAMERA if k % 7 == 0 else SENSOR_PROX)
        journal.log_observation(payload)
        m = bus.decode(payload)
        engine.queue_observation(1, m.entries)
        poses = [(1, 20.0 + k % 80, 40.0 + k % 150), (2, 100.0, 200.0 - k % 100)]
        journal.log_step(engine.step_count + 1, k * 0.1, poses)
        engine.step(poses=poses, now=k * 0.1)


def same(a: MapEngine, b: MapEngine):
    return (np.array_equal(a.grid.p, b.grid.p) and np.array_equal(a.grid.visits, b.grid.visits)
            and a.step_count == b.step_count and a.coverage_n == b.coverage_n)


def test_replay_without_checkpoint_is_identical(tmp_path, cfg):
    j = Journal(tmp_path, fsync="never")
    live = j.recover(cfg).engine
    drive(live, j, 35)
    j.close()
    rec = Journal(tmp_path).recover(cfg)
    assert rec.steps_replayed == 35 and same(rec.engine, live)


def test_checkpoint_then_log_is_identical_and_meta_survives(tmp_path, cfg):
    j = Journal(tmp_path, fsync="always")
    live = j.recover(cfg).engine
    j.log_meta({"start_stamp": 12.5})
    drive(live, j, 20)
    j.checkpoint(live, {"start_stamp": 12.5})
    drive(live, j, 13, start=20)
    j.log_meta({"complete_stamp": 99.0})
    j.close()
    rec = Journal(tmp_path).recover(cfg)
    assert rec.steps_replayed == 13 and same(rec.engine, live)
    assert rec.meta == {"start_stamp": 12.5, "complete_stamp": 99.0}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.npz", "log-1.bin"]


def test_accepted_observation_without_a_step_is_not_lost(tmp_path, cfg):
    j = Journal(tmp_path)
    live = j.recover(cfg).engine
    drive(live, j, 5)
    j.log_observation(obs(3, 0, (60.5, 60.5)))      # accepted, then the process dies
    rec = Journal(tmp_path).recover(cfg)
    assert rec.pending_observations == 1
    rec.engine.step(poses=[])
    assert np.isclose(rec.engine.grid.p[60, 60], 0.6)


def test_torn_tail_is_cut_and_appending_continues(tmp_path, cfg):
    j = Journal(tmp_path)
    live = j.recover(cfg).engine
    drive(live, j, 8)
    j.close()
    with open(tmp_path / "log-0.bin", "ab") as f:
        f.write(b"\x30\x00\x00\x00\x01\x02")          # half-written record
    j2 = Journal(tmp_path)
    rec = j2.recover(cfg)
    assert rec.truncated_bytes == 6 and same(rec.engine, live)
    drive(rec.engine, j2, 4, start=8)
    j2.close()
    assert Journal(tmp_path).recover(cfg).steps_replayed == 12
