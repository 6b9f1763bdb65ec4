"""Recording never blocks the bus path: with the disk stalled, observations are still applied and
maps still published, the bounded recording queue drops (bulk MCAP first) and counts; payloads
are validated before they are recorded, so junk does not grow bus.mcap; tables keyed by
untrusted input stay bounded."""
import json
import os
import threading
import time

import numpy as np
import zenoh
from mas_protocol import bus

from state_server import config, recorder
from state_server.journal import Journal
from state_server.service import MAX_SENDERS
from zbus import Client, wait_for


def _cfg(**records):
    return config.from_dict({"arena": {"width_cm": 60.0, "length_cm": 60.0},
                             "records": {"report_final": False, **records}})


def test_stalled_disk_does_not_block_observations_or_maps(live_server, endpoint):
    s = live_server(cfg=_cfg(queue_jobs=200, checkpoint_every_steps=20), robots={1})
    srv = s.server
    gate = threading.Event()
    srv.recorder.put("records", gate.wait)          # the disk "hangs" on this write
    c = Client(endpoint)
    try:
        maps = []
        sub = c.s.declare_subscriber("mas/map", lambda smp: maps.append(smp))
        # Enough traffic to overflow the queue: every pose, observation and step is a job.
        for k in range(300):
            c.pose(1, 20.0, 20.0)
            c.obs(1, (40.5, 10.5 + (k % 40)))
            time.sleep(0.002)
        # Applied while nothing reached the disk: the engine saw the observations ...
        assert wait_for(lambda: srv.engine.grid.p[40, 10:50].max() > 0.5, timeout=10)
        # ... and the map went out.
        n = len(maps)
        assert wait_for(lambda: len(maps) > n + 3, timeout=10)
        st = srv.recorder.stats()
        assert st["dropped"].get("mcap", 0) > 0, st           # bulk jobs are dropped first
        assert srv.recorder.queued() <= 201
        sub.undeclare()
    finally:
        gate.set()
        c.close()
    s.stop()
    m = json.loads((srv.records.dir / "metrics.json").read_text())
    assert m["recording"]["dropped"].get("mcap", 0) > 0 and m["recording"]["disk_error"] is None
    # The journal on disk is still a replayable prefix and the final checkpoint holds the map.
    rec = Journal(srv.records.journal_dir).recover(srv.cfg)
    assert np.array_equal(rec.engine.grid.p, srv.engine.grid.p)


def test_dropped_journal_record_suspends_the_log_until_the_next_checkpoint(tmp_path, cfg):
    j = Journal(tmp_path / "journal", fsync="never")
    eng = j.recover(cfg).engine
    r = recorder.Recorder(max_items=2, max_bytes=1 << 20)
    feed = recorder.JournalFeed(j, r)
    gate = threading.Event()
    r.put("records", gate.wait)
    feed.append("log_step", 1, 0.1, [])        # queued (2nd slot)
    feed.append("log_step", 2, 0.2, [])        # dropped: the queue is full
    assert feed.needs_checkpoint
    gate.set()
    assert r.drain(5)
    feed.append("log_step", 3, 0.3, [])        # after the hole: not written
    assert r.drain(5) and feed.skipped == 1
    for _ in range(3):
        eng.step(poses=[])
    feed.checkpoint(eng.state_arrays(), {"x": 1})
    assert not feed.needs_checkpoint
    feed.append("log_step", 4, 0.4, [])        # written again after the checkpoint
    feed.close()
    assert r.close(5)
    back = Journal(tmp_path / "journal").recover(cfg)
    assert back.engine.step_count == 4 and back.meta == {"x": 1}


def test_junk_payloads_do_not_grow_bus_mcap(live_server, endpoint):
    s = live_server(cfg=_cfg(), robots={1})
    srv = s.server
    c = Client(endpoint)
    junk = os.urandom(10 * 1024 * 1024)
    try:
        for key in ("mas/pose/1", "mas/obs/1", "mas/telemetry/1", "mas/heartbeat/agent/1"):
            # BLOCK: a 10 MB put may otherwise be dropped by the sender's own congested queue.
            c.s.put(key, junk, congestion_control=zenoh.CongestionControl.BLOCK)
        assert wait_for(lambda: srv.rejects.total() >= 4, timeout=20), srv.rejects.snapshot()
        c.pose(1, 20.0, 20.0)
        assert wait_for(lambda: srv.engine.step_count > 5, timeout=10)
    finally:
        c.close()
    s.stop()
    size = srv.mcap.path.stat().st_size
    assert size < 1024 * 1024, f"bus.mcap grew to {size} bytes from rejected junk"


def test_large_valid_payload_is_not_recorded_beyond_the_cap(tmp_path):
    from state_server.mcap_log import McapRecorder
    m = McapRecorder(tmp_path / "bus.mcap", max_payload=2048, max_channels=2)
    m.raw("mas/a", b"x" * 4096, 1.0)
    m.raw("mas/a", b"x" * 100, 1.0)
    m.raw("mas/b", b"y", 1.0)
    m.raw("mas/c", b"z", 1.0)                  # a third topic: over the channel bound
    m.close()
    assert m.skipped == {"too_large": 1, "channels": 1}
    from mcap.reader import make_reader
    with open(tmp_path / "bus.mcap", "rb") as f:
        got = [(ch.topic, len(msg.data)) for _, ch, msg in make_reader(f).iter_messages()]
    assert got == [("mas/a", 100), ("mas/b", 1)]


def _accepted(srv) -> int:
    """Robot 1's observations the sequence check accepted (applied at the next step)."""
    t = srv._obs_seq.get(1)
    return 0 if t is None else t.accepted


def test_one_forged_sequence_number_does_not_inflate_observation_gaps(live_server, endpoint):
    srv = live_server(cfg=_cfg(), robots={1}).server
    c = Client(endpoint)
    try:
        c.obs(1, (10.5, 10.5), seq=0)                   # an agent's seqs start at 0
        c.obs(1, (11.5, 10.5), seq=3)                   # two lost: a real gap
        c.obs(1, (12.5, 10.5), seq=3 + 2_000_000_000)   # fuzzed
        c.obs(1, (12.5, 11.5), seq=4)                   # the agent goes on: its jump was real
        assert wait_for(lambda: srv.obs_seq_jumps == 1 and _accepted(srv) == 3, timeout=5)
        assert srv.obs_gaps == 2
    finally:
        c.close()


def test_a_forged_jump_that_nothing_follows_counts_no_gaps(live_server, endpoint):
    """What broke: the soak's hostile peer sent seq + 999 with a robot's real epoch near the
    end of a mission (or just before its agent host restarted); nothing confirmed the jump, and
    metrics.json said observation_seq_gaps 995 to 1992 with no real observation lost."""
    srv = live_server(cfg=_cfg(), robots={1}).server
    c = Client(endpoint)
    try:
        for s in range(5):
            c.obs(1, (10.5 + s, 10.5), seq=s)
        c.obs(1, (30.5, 10.5), seq=4 + 999)            # forged, within the late window
        assert wait_for(lambda: _accepted(srv) == 6, timeout=5)
        assert srv.obs_gaps == 0
        c.obs(1, (30.5, 11.5), seq=4 + 1000)           # the sender does go on from there
        assert wait_for(lambda: _accepted(srv) == 7, timeout=5)
        assert srv.obs_gaps == 998
    finally:
        c.close()


def test_heartbeat_senders_and_robot_ids_from_the_bus_stay_bounded(live_server, endpoint):
    srv = live_server(cfg=_cfg()).server                 # no --robots: any id is accepted
    c = Client(endpoint)
    try:
        hb = bus.Heartbeat(1, 0, 0.0, bus.ROLE_AGENT, bus.STATE_RUNNING, 5).encode()
        for k in range(MAX_SENDERS + 100):
            c.put(f"mas/heartbeat/agent/{k}", hb)
        for k in range(50):
            c.put(f"mas/heartbeat/junk{k}/x/y", hb)       # not a heartbeat key
        assert wait_for(lambda: srv.senders_evicted == 100, timeout=10), srv.senders_evicted
        assert len(srv.heartbeats) == MAX_SENDERS
        assert wait_for(lambda: srv.rejects.snapshot().get("bad_key") == 50, timeout=5)
        for rid in range(300):
            c.telemetry(rid, 1.0, 1.0)
        assert wait_for(lambda: srv.rejects.snapshot().get("too_many_robots") == 300 - 256, timeout=10)
        assert len(srv.telemetry) == 256
    finally:
        c.close()


def test_recorder_stops_at_the_first_disk_error_and_reports_it_once(tmp_path):
    errors = []
    r = recorder.Recorder(on_error=errors.append)

    def full():
        raise OSError(28, "No space left on device", str(tmp_path / "series.csv"))

    r.put("records", full)
    r.put("mcap", lambda: None)
    assert r.drain(5)
    assert r.put("journal", lambda: None) is False
    r.close(1)
    assert len(errors) == 1 and errors[0].message == "No space left on device"
    assert errors[0].filename.endswith("series.csv") and recorder.is_disk_full_or_read_only(errors[0])
    assert r.stats()["dropped"]["journal"] == 1



def test_observation_flood_before_the_start_stays_bounded(live_server, endpoint):
    from state_server.service import MAX_PENDING_OBS
    srv = live_server(cfg=_cfg(), robots={1}).server      # no pose yet: no step applies them
    c = Client(endpoint)
    try:
        for _ in range(MAX_PENDING_OBS + 200):
            c.obs(1, (10.5, 10.5))
        assert wait_for(lambda: srv.rejects.snapshot().get("overload") == 200, timeout=30), srv.rejects.snapshot()
        assert len(srv.engine.pending) == MAX_PENDING_OBS
    finally:
        c.close()
