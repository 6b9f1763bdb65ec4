"""The state-server process around the map engine: Zenoh rendezvous session, input validation
(reject, count, log once per reason per interval), the step loop on the mission clock, map and
event publication, the queryables for late joiners, journal, run records, MCAP and reports.

Threads: Zenoh callbacks only validate and queue under `_lock`; the step loop (the caller of
run()) is the only writer of the grid, and readers from callbacks take `_lock`. Neither touches
the disk: journal, run records and MCAP are write jobs on the recorder's bounded queue
(recorder.py), run in order by its writer thread, dropped and counted when the queue is full.
A disk error (ENOSPC, EROFS ...) stops recording and aborts the mission.
"""
from __future__ import annotations

import json
import logging
import os
import math
import threading
import time
import zlib
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from pathlib import Path

import zenoh
from mas_protocol import bus, zsession
from mas_protocol.clock_offset import ClockResponder
from mas_protocol.clock import MissionClock
from mas_protocol.rejects import RejectCounter
from mas_protocol import seq as seq_mod
from mas_protocol.seq import SeqTracker

from . import __version__
from .config import Config
from .engine import StepResult
from .journal import Journal
from .mcap_log import McapRecorder
from .plausibility import Plausibility
from .recorder import DiskError, JournalFeed, Recorder
from .records import RunRecords, build_metrics, snapshot_state, write_fallback

log = logging.getLogger("state_server")
LIVE_REPORT_MIN_WALL_S = 10.0   # wall s between live metrics screens (the final one is always drawn)
OBS_DIGESTS_KEPT = 512     # per robot: (epoch, seq) -> crc32 of the newest accepted, to know a resend
ACK_MIN_INTERVAL_S = 0.2    # mission s between two acknowledgements of a robot (at most 5 Hz) ...
ACK_MAX_INTERVAL_S = 1.0    # ... and at least one per second
MAP_SEQ_RESERVE = 4096   # map seqs reserved in the journal ahead of use: a restart resumes above them
MAX_SENDERS = 256        # heartbeat senders remembered (oldest evicted, counted)
MAX_ANY_ROBOTS = 256     # distinct robot ids accepted when no --robots list is given
MAX_PENDING_OBS = 5000   # observations waiting for the next step (before the start they wait)
CLOSE_DRAIN_S = 30.0     # wall s close() waits for queued records to reach the disk
OBS_SEQ_COUNTS = ("gaps", "jumps", "duplicates", "restarts", "resyncs", "collisions", "reverts",
                  "conflicts", "stale", "reclaims")   # SeqTracker counters kept across restarts


@dataclass
class ServerOptions:
    endpoint: str = zsession.DEFAULT_ENDPOINT
    zenoh_config: str | None = None
    run_dir: Path = Path("runs/latest")
    robots: set[int] | None = None     # known robot ids; None accepts any id
    prefix: str = zsession.DEFAULT_PREFIX
    exit_on_complete: bool = False
    argv: list[str] = field(default_factory=list)


def _key_id(key: str) -> int | None:
    try:
        return int(key.rsplit("/", 1)[1])
    except (IndexError, ValueError):
        return None


class StateServer:
    def __init__(self, cfg: Config, opts: ServerOptions, clock: MissionClock | None = None):
        self.cfg = cfg
        self.opts = opts
        self.clock = clock or MissionClock()
        self.rejects = RejectCounter(log, cfg.server.reject_log_interval_s)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.disk_error: DiskError | None = None
        self.fallback_path: Path | None = None
        self._disk_failed = threading.Event()
        self._closing = False
        self.records = RunRecords(opts.run_dir)
        self.recorder = Recorder(cfg.records.queue_jobs, int(cfg.records.queue_mb * 1e6),
                                 on_error=self._on_disk_error,
                                 log_interval_s=cfg.server.reject_log_interval_s)
        self.journal = Journal(self.records.journal_dir, cfg.records.fsync, cfg.records.fsync_interval_s)
        rec = self.journal.recover(cfg)
        self.jfeed = JournalFeed(self.journal, self.recorder)
        self.engine = rec.engine
        self.meta: dict = rec.meta
        self.recovered = rec
        self.telemetry: dict[int, bus.Telemetry] = {}
        self.heartbeats: dict[str, float] = {}
        # Our own incarnation on the bus: receivers reset our sequence state when it changes.
        self.epoch = bus.new_epoch()
        # Per-robot observation sequence state (mas_protocol.seq), resumed from the journal.
        self._obs_seq: dict[int, SeqTracker] = {}
        # The checkpoint keeps each tracker's open holes and digests (a forged step ahead must
        # not make the resumed server drop the real late ones); the log after it replays the
        # observations accepted since, in order.
        for rid, st in self.meta.get("obs_seq", {}).items():
            self._obs_tracker(int(rid)).restore(st)
        self._obs_base = dict(self.meta.get("obs_seq_counts", {}))
        self._rejects_base = self._earlier_rejects(rec)
        self._obs_digests: dict[int, OrderedDict] = {}
        for rid, epoch, seq, digest in rec.obs_log:
            self._obs_tracker(rid).replay(epoch, seq, digest)
            self._keep_digest(rid, epoch, seq, digest)
        for t in self._obs_seq.values():
            t.mark_resumed()
        # Observations accepted whose journal record is not yet written: not acknowledged
        # until it is (robot -> deque of (journal record number, epoch, seq)).
        self._obs_unjournaled: dict[int, deque] = {}
        self._ack_pubs: dict[int, object] = {}
        self._ack_last: dict[int, tuple] = {}     # robot -> (ack body, mission time published)
        self._ack_seq: dict[int, int] = {}
        # Re-sent observations the server had already applied (dropped, not rejections).
        self.obs_resends_applied = int(self.meta.get("obs_resends_applied", 0))
        self.plausible = Plausibility(cfg.server)
        self.senders_evicted = 0
        self.agent_events_on_run_key = 0    # escapes / camera off from an agent host before event/agent
        self._robot_ids: set[int] = set()
        # The map seq never goes back: a restart resumes above the last reservation journaled
        # before any map used it (the checkpoint's map_seq alone lagged, 674 after 700).
        self._map_seq = max(int(self.meta.get("map_seq", 0)), int(self.meta.get("map_seq_reserved", 0)))
        self._map_seq_reserved = self._map_seq
        self._event_seq = int(self.meta.get("event_seq", 0))
        self._hb_seq = 0
        self._last_event: bytes | None = bytes.fromhex(self.meta["last_event"]) if "last_event" in self.meta else None
        self._report_thread: threading.Thread | None = None
        self._own_events: set[bytes] = set()
        self._next_mcap_map = 0.0
        self.mcap = McapRecorder(self.records.next_mcap_path(),
                                 max_payload=cfg.records.mcap_max_payload_bytes) if cfg.records.mcap else None
        self.recorder.where.update({"records": str(self.records.dir), "journal": str(self.journal.folder),
                                    "mcap": str(self.mcap.path) if self.mcap else ""})
        self.session: zenoh.Session | None = None
        self._started_wall = time.monotonic()
        self.exit_reason = ""
        if rec.steps_replayed or rec.observations_replayed:
            log.info("resumed run at step %d (%d steps, %d observations replayed, %d cut bytes)",
                     self.engine.step_count, rec.steps_replayed, rec.observations_replayed,
                     rec.truncated_bytes)

    # --- properties -------------------------------------------------------------------------
    @property
    def start_stamp(self) -> float | None:
        return self.meta.get("start_stamp")

    @property
    def complete_stamp(self) -> float | None:
        return self.meta.get("complete_stamp")

    def _set_meta(self, **items) -> None:
        """Caller holds _lock: the journal and the meta change together."""
        self.meta.update(items)
        self.jfeed.append("log_meta", dict(items))

    def _write(self, fn, *args, size: int = 0, bulk: bool = False) -> bool:
        """A run-records write job for the recorder thread (never blocks, except while closing)."""
        wait = CLOSE_DRAIN_S if self._closing else 0.0
        return self.recorder.put("records", fn, *args, size=size, bulk=bulk, wait=wait)

    def _on_disk_error(self, err: DiskError) -> None:
        """Recorder thread: recording has stopped; the step loop aborts the mission."""
        self.disk_error = err
        self._disk_failed.set()

    # --- bus set-up -------------------------------------------------------------------------
    def open(self) -> None:
        p = self.opts.prefix
        self.session = zsession.open_rendezvous(self.opts.endpoint, self.opts.zenoh_config)
        s = self.session
        self._map_pub = s.declare_publisher(bus.key_map(p), congestion_control=zenoh.CongestionControl.DROP,
                                            priority=zenoh.Priority.DATA_HIGH,
                                            reliability=zenoh.Reliability.RELIABLE)
        self._event_pub = s.declare_publisher(bus.key_event(p), congestion_control=zenoh.CongestionControl.BLOCK,
                                              priority=zenoh.Priority.INTERACTIVE_HIGH,
                                              reliability=zenoh.Reliability.RELIABLE)
        self._hb_pub = s.declare_publisher(bus.key_heartbeat(p, "server", 0),
                                           congestion_control=zenoh.CongestionControl.DROP)
        self._decls = [
            s.declare_subscriber(f"{p}/pose/*", self._guard(self._on_pose)),
            s.declare_subscriber(f"{p}/obs/*", self._guard(self._on_obs)),
            s.declare_subscriber(f"{p}/telemetry/*", self._guard(self._on_telemetry)),
            s.declare_subscriber(f"{p}/heartbeat/**", self._guard(self._on_heartbeat)),
            s.declare_subscriber(bus.key_event(p), self._guard(self._on_event)),
            s.declare_subscriber(bus.key_event_agent(p, "*"), self._guard(self._on_agent_event)),
            s.declare_queryable(bus.key_map_current(p), self._guard(self._on_map_query)),
            s.declare_queryable(bus.key_event_last(p), self._guard(self._on_event_query)),
        ]
        # Agent hosts on other machines correct pose ages by their offset to this clock.
        self._decls.append(ClockResponder(s, p, self.clock, "server", 0, self.rejects))
        self._write(self.records.write_config, self.cfg, {
            "version": __version__, "endpoint": self.opts.endpoint, "prefix": p,
            "zenoh_config": self.opts.zenoh_config, "argv": self.opts.argv,
            "robots": sorted(self.opts.robots) if self.opts.robots is not None else None,
            "time_scale": self.clock.scale, "time_origin": self.clock.origin})
        if self.cfg.server.start_on == "ready" and self.start_stamp is None:
            self._start(self.clock.now(), "server ready")

    def _guard(self, fn):
        def handler(arg):
            try:
                fn(arg)
            except Exception:  # a bad sample must never take the server down
                log.exception("error handling %s", getattr(arg, "key_expr", "query"))
        return handler

    # --- inputs -----------------------------------------------------------------------------
    def _decode(self, payload: bytes, expect: str, key: str):
        try:
            msg = bus.decode(payload, expect)
        except bus.DecodeError as e:
            self.rejects.reject(e.reason, f"{key}: {e}")
            return None
        kid = _key_id(key)
        if kid is None or kid != msg.robot_id:
            self.rejects.reject("bad_value", f"{key}: robot_id {msg.robot_id} does not match the key")
            return None
        if self.opts.robots is not None and msg.robot_id not in self.opts.robots:
            self.rejects.reject("unknown_robot", f"{key}: robot {msg.robot_id}")
            return None
        if self.opts.robots is None and msg.robot_id not in self._robot_ids:
            # Any id is accepted, but not without bound: per-robot tables are keyed by it.
            with self._lock:
                if len(self._robot_ids) >= MAX_ANY_ROBOTS:
                    self.rejects.reject("too_many_robots", f"{key}: robot {msg.robot_id} after "
                                        f"{MAX_ANY_ROBOTS} others (give --robots)")
                    return None
                self._robot_ids.add(msg.robot_id)
        return msg

    def _record(self, key: str, payload: bytes) -> None:
        """Record a payload that passed validation (rejected ones are counted, not recorded)."""
        if self.mcap is not None:
            self.recorder.put("mcap", self.mcap.raw, key, payload, self.clock.now(),
                              size=len(payload), bulk=True)

    def _on_pose(self, sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        msg = self._decode(payload, "pose", key)
        if msg is None:
            return
        if msg.tracking_valid and not self.engine.grid.in_arena(msg.x, msg.z):
            self.rejects.reject("out_of_arena", f"{key}: pose ({msg.x:.1f}, {msg.z:.1f})")
            return
        with self._lock:
            # The server's own receive time: bridge stamps may come from another host clock.
            now = self.clock.now()
            if msg.tracking_valid:
                why = self.plausible.pose(msg.robot_id, msg.x, msg.z, now)
                if why is not None:
                    self.rejects.reject(why, f"{key}: pose ({msg.x:.1f}, {msg.z:.1f}) is further "
                                        f"than robot {msg.robot_id} can have driven")
                    return
            self.engine.set_pose(msg.robot_id, msg.x, msg.z, msg.heading, msg.tracking_valid, now)
            if msg.tracking_valid and self.start_stamp is None:
                self._start(now, f"first pose from robot {msg.robot_id}")
        self._record(key, payload)

    def _on_obs(self, sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        msg = self._decode(payload, "obs", key)
        if msg is None:
            return
        with self._lock:
            if len(self.engine.pending) >= MAX_PENDING_OBS:
                # Only before the mission starts can they pile up (each step applies them all):
                # a peer flooding observations then must not grow memory and the journal.
                self.rejects.reject("overload", f"{key}: {MAX_PENDING_OBS} observations already "
                                    "wait for the next step")
                return
            t = self._obs_tracker(msg.robot_id)
            before = (t.epoch, t.last)
            now = self.clock.now()
            digest = zlib.crc32(payload)
            known = self._obs_digests.get(msg.robot_id, {}).get((msg.epoch, msg.seq))
            if known == digest or (known is None and t.applied(msg.epoch, msg.seq, digest)):
                # An agent host publishes again what no acknowledgement covered yet (the ack
                # was in flight, or the server was down): applied once already, dropped and
                # counted apart, neither a rejection nor a step of the sequence state.
                self.obs_resends_applied += 1
                return
            v = t.check(msg.epoch, msg.seq, digest, now)
            if not v.accept:
                # A duplicate, a far jump within the sender's epoch, or another epoch while the
                # robot's is live (forged or fuzzed: one such sample must neither be applied
                # nor freeze the robot's later ones).
                self.rejects.reject(v.reason, f"{key}: seq {msg.seq} after {before[1]} "
                                    f"(epoch {msg.epoch:08x}, the robot's {before[0]:08x})")
                return
            if v.restart:
                log.info("robot %d: its agent host restarted (epoch %08x after %08x, seq %d "
                         "after %d)", msg.robot_id, msg.epoch, before[0], msg.seq, before[1])
            elif v.reclaim:
                log.warning("robot %d: epoch %08x is back (seq %d): the takeover by %08x is "
                            "undone", msg.robot_id, msg.epoch, msg.seq, before[0])
            elif v.resync:
                log.warning("robot %d: observation seq re-anchored at %d after %d consistent "
                            "far-jumped samples", msg.robot_id, msg.seq, t.resync_after)
            elif v.reverted:
                log.warning("robot %d: observation seq jump undone: its agent went on at %d, "
                            "not from %d", msg.robot_id, msg.seq, before[1])
            kept = []
            for e in msg.entries:
                why = self.plausible.entry(msg.robot_id, e.sensor, e.x, e.z, msg.stamp, now)
                if why is None:
                    kept.append(e)
                else:
                    self.rejects.reject(why, f"{key}: sensor {e.sensor} entry ({e.x:.1f}, {e.z:.1f}) "
                                        f"out of robot {msg.robot_id}'s reach")
            if len(kept) != len(msg.entries):
                # The journal replays what was applied, not what was sent.
                msg.entries = kept
                payload = msg.encode()
            for reason in self.engine.queue_observation(msg.robot_id, msg.entries):
                self.rejects.reject(reason, f"{key}: entry outside the arena or bad sensor")
            self._keep_digest(msg.robot_id, msg.epoch, msg.seq, digest)
            self.jfeed.append("log_observation", payload, size=len(payload))
            self._obs_unjournaled.setdefault(msg.robot_id, deque()).append(
                (self.jfeed.last_sent, msg.epoch, msg.seq))
        self._record(key, payload)

    def _earlier_rejects(self, rec) -> dict[str, int]:
        """Reject counts of this run's earlier server processes: the newer of the checkpoint's
        and the last metrics.json's (both are totals over the run, so per reason the larger)."""
        if not (rec.meta or rec.steps_replayed or rec.observations_replayed):
            return {}        # a fresh run: a metrics.json in the folder is not ours
        base = {k: int(v) for k, v in self.meta.get("rejects", {}).items()}
        try:
            old = json.loads((self.records.dir / "metrics.json").read_text()).get("rejects") or {}
        except (OSError, ValueError, AttributeError) as e:
            old = {}
            if not isinstance(e, FileNotFoundError):
                log.warning("earlier metrics.json unreadable (%s): reject counts resume from "
                            "the checkpoint's", e)
        for k, v in old.items():
            if isinstance(v, int) and v > base.get(k, 0):
                base[k] = v
        return base

    def reject_counts(self) -> dict[str, int]:
        """Rejected inputs per reason over the whole run, earlier server processes included."""
        out = dict(self._rejects_base)
        for k, v in self.rejects.snapshot().items():
            out[k] = out.get(k, 0) + v
        return out

    def _obs_tracker(self, robot_id: int) -> SeqTracker:
        t = self._obs_seq.get(robot_id)
        if t is None:
            # The late-message window: observations are reliable data, and a forged seq a
            # little ahead of a running agent must not cost it the messages it overtook.
            # from_zero: an agent host's seqs start at 0 under each epoch, so those it sent
            # before this server saw its epoch (the server was down) are holes, taken late.
            t = self._obs_seq[robot_id] = SeqTracker(
                window=seq_mod.MAX_JUMP, takeover_s=self.cfg.server.epoch_takeover_s,
                from_zero=True)
        return t

    # --- acknowledgements (protocol/bus.md "Observation acknowledgement") -------------------
    def _keep_digest(self, robot_id: int, epoch: int, seq: int, digest) -> None:
        d = self._obs_digests.setdefault(robot_id, OrderedDict())
        d[(epoch, seq)] = digest
        d.move_to_end((epoch, seq))
        if len(d) > OBS_DIGESTS_KEPT:
            d.popitem(last=False)

    def obs_ack(self, robot_id: int) -> tuple[int, int, bytes] | None:
        """(agent epoch, next_seq, acked bitmap) of what of robot_id's observations is applied
        and journaled, None before its first. Caller holds _lock."""
        t = self._obs_seq.get(robot_id)
        if t is None or t.epoch is None:
            return None
        mod, last = seq_mod.SEQ_MOD, t.last
        behind = lambda s: (last - s) % mod      # noqa: E731
        missing = t.open_holes()
        q = self._obs_unjournaled.get(robot_id)
        written = self.jfeed.written
        while q and q[0][0] <= written:
            q.popleft()
        if q:
            missing.update(s for _, e, s in q if e == t.epoch and behind(s) <= t.window)
        if not missing:
            return t.epoch, (last + 1) % mod, bytes(bus.ACK_WINDOW // 8)
        oldest = max(missing, key=behind)
        nxt = oldest
        acked = []
        for k in range(1, min(bus.ACK_WINDOW, behind(oldest)) + 1):
            s = (oldest + k) % mod
            if s not in missing:
                acked.append(s)
        return t.epoch, nxt, bus.ack_bitmap(nxt, acked)

    def publish_acks(self, now: float) -> int:
        """Acknowledge each robot's observations: on change (at most every 0.2 mission s) and
        at least once per mission second. Returns how many were published."""
        out = []
        with self._lock:
            for rid in sorted(self._obs_seq):
                a = self.obs_ack(rid)
                if a is None:
                    continue
                prev = self._ack_last.get(rid)
                if prev is not None:
                    since = now - prev[1]
                    if since < ACK_MIN_INTERVAL_S or (prev[0] == a and since < ACK_MAX_INTERVAL_S):
                        continue
                seq = self._ack_seq.get(rid, -1) + 1 & 0xFFFFFFFF
                self._ack_seq[rid] = seq
                self._ack_last[rid] = (a, now)
                out.append((rid, bus.ObsAck(rid, seq, now, a[0], a[1], a[2], self.epoch).encode()))
        for rid, payload in out:
            pub = self._ack_pubs.get(rid)
            if pub is None:
                pub = self._ack_pubs[rid] = self.session.declare_publisher(
                    bus.key_obs_ack(self.opts.prefix, rid),
                    congestion_control=zenoh.CongestionControl.DROP,
                    reliability=zenoh.Reliability.RELIABLE)
            pub.put(payload)
        return len(out)

    def _obs_count(self, name: str) -> int:
        """A sequence counter over all robots, including those of earlier incarnations."""
        return int(self._obs_base.get(name, 0)) + sum(getattr(t, name) for t in self._obs_seq.values())

    @property
    def obs_gaps(self) -> int:
        """Observation seqs missing: the holes behind each robot's newest confirmed seq (the
        holes a forward jump opened count once the robot's next message confirms it; a forged
        jump that nothing confirmed left up to 1000 in the soak's metrics). The checkpoint
        keeps the raw counts (_obs_count), so a restored jump is still told apart."""
        return self._obs_count("gaps") - sum(t.unconfirmed_gaps() for t in self._obs_seq.values())

    @property
    def obs_seq_jumps(self) -> int:
        return self._obs_count("jumps")

    @property
    def obs_restarts(self) -> int:
        return self._obs_count("restarts")

    def _on_telemetry(self, sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        msg = self._decode(payload, "telemetry", key)
        if msg is not None:
            with self._lock:
                self.telemetry[msg.robot_id] = msg
            self._record(key, payload)

    def _heartbeat_key_ok(self, key: str) -> bool:
        """<prefix>/heartbeat/<role>/<id> with a known role and a 16-bit id."""
        head = f"{self.opts.prefix}/heartbeat/"
        if not key.startswith(head):
            return False
        parts = key[len(head):].split("/")
        return (len(parts) == 2 and parts[0] in bus.ROLES and parts[1].isdigit()
                and len(parts[1]) <= 5 and int(parts[1]) <= 0xFFFF)

    def _on_heartbeat(self, sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        if key == bus.key_heartbeat(self.opts.prefix, "server", 0):
            return
        if not self._heartbeat_key_ok(key):
            self.rejects.reject("bad_key", f"heartbeat on {key[:80]!r}")
            return
        try:
            bus.decode(payload, "heartbeat")
        except bus.DecodeError as e:
            self.rejects.reject(e.reason, f"{key}: {e}")
            return
        with self._lock:
            if key not in self.heartbeats and len(self.heartbeats) >= MAX_SENDERS:
                oldest = min(self.heartbeats, key=self.heartbeats.__getitem__)
                del self.heartbeats[oldest]
                self.senders_evicted += 1
            self.heartbeats[key] = self.clock.now()
        self._record(key, payload)

    def _on_event(self, sample: zenoh.Sample) -> None:
        """Events from the tool (abort, robot dropped) go into the event log."""
        payload = sample.payload.to_bytes()
        try:
            ev = bus.decode(payload, "event")
        except bus.DecodeError as e:
            self.rejects.reject(e.reason, f"event: {e}")
            return
        if payload in self._own_events:
            return
        if ev.event in bus.AGENT_EVENTS:
            # An agent host from before <p>/event/agent/<id>: kept (these change no state) but
            # counted, since its robot_id cannot be checked against a key.
            with self._lock:
                self.agent_events_on_run_key += 1
                first = self.agent_events_on_run_key == 1
            if first:
                log.warning("robot %d sent event %d on %s, not on %s (an older agent host)", ev.robot_id,
                            ev.event, bus.key_event(self.opts.prefix), bus.key_event_agent(self.opts.prefix, ev.robot_id))
        self._record(str(sample.key_expr), payload)
        self._write(self.records.event, {"source": "bus", "event": ev.event, "robot_id": ev.robot_id,
                            "stamp": ev.stamp, "reason": ev.reason})
        if ev.event == bus.EVENT_ABORT:
            log.warning("abort event from the bus: %s", ev.reason)

    def _on_agent_event(self, sample: zenoh.Sample) -> None:
        """An agent host's escape or camera-off event, on <p>/event/agent/<id>: its robot_id must
        be the key's (counted bad_value otherwise, like any robot key), and no run event travels
        there; it goes into the event log like the tool's."""
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        ev = self._decode(payload, "event", key)
        if ev is None:
            return
        if ev.event not in bus.AGENT_EVENTS:
            self.rejects.reject("bad_value", f"{key}: event {ev.event} is a run event, not an agent's")
            return
        self._record(key, payload)
        self._write(self.records.event, {"source": "bus", "event": ev.event, "robot_id": ev.robot_id,
                                         "stamp": ev.stamp, "reason": ev.reason})

    def _on_map_query(self, query: zenoh.Query) -> None:
        visits = self.cfg.server.map_visits
        if query.payload is not None and len(query.payload.to_bytes()) > 0:
            try:
                req = bus.decode(query.payload.to_bytes(), "map_request")
                visits = bool(req.planes & bus.PLANE_VISITS)
            except bus.DecodeError as e:
                self.rejects.reject(e.reason, f"map request: {e}")
        query.reply(bus.key_map_current(self.opts.prefix), self._map_msg(visits, advance=False).encode())

    def _on_event_query(self, query: zenoh.Query) -> None:
        last = self._last_event
        if last is not None:
            query.reply(bus.key_event_last(self.opts.prefix), last)

    # --- outputs ----------------------------------------------------------------------------
    def _map_msg(self, visits: bool, advance: bool) -> bus.MapMsg:
        with self._lock:
            if advance:
                self._map_seq += 1
                if self._map_seq + MAP_SEQ_RESERVE // 2 > self._map_seq_reserved:
                    # Journaled long before a map uses it (half a block ahead), so a SIGKILL
                    # at any point leaves a reservation at or above every published seq.
                    self._map_seq_reserved = self._map_seq + MAP_SEQ_RESERVE
                    self._set_meta(map_seq_reserved=self._map_seq_reserved)
            g = self.engine.grid
            return bus.MapMsg(self._map_seq, self.clock.now(), g.rows, g.cols, g.cell, 0.0, 0.0,
                              min(self.engine.coverage_n, 0xFFFF), self.engine.explored_fraction,
                              self.engine.step_count, g.quantised(),
                              g.visits_u8() if visits else None, bus.ENCODING_ZLIB, self.epoch)

    def publish_map(self) -> bytes:
        msg = self._map_msg(self.cfg.server.map_visits, advance=True)
        payload = msg.encode()
        self._map_pub.put(payload)
        if msg.stamp >= self._next_mcap_map:
            self._record(bus.key_map(self.opts.prefix), payload)
            self._next_mcap_map = msg.stamp + 1.0 / self.cfg.records.mcap_map_hz
        return payload

    def _event(self, event: int, reason: str, now: float) -> None:
        """Caller holds _lock."""
        self._event_seq += 1
        start = self.start_stamp if self.start_stamp is not None else now
        ev = bus.Event(bus.NO_ROBOT, self._event_seq, now, now - start,
                       self.engine.explored_fraction, event, reason[:200], self.epoch)
        payload = ev.encode()
        self._last_event = payload
        self._own_events.add(payload)
        self._set_meta(event_seq=self._event_seq, last_event=payload.hex())
        self._write(self.records.event, {"source": "server", "event": event, "stamp": now,
                            "mission_time": now - start, "step": self.engine.step_count,
                            "explored_fraction": self.engine.explored_fraction, "reason": reason})
        if self.session is not None:
            self._event_pub.put(payload)
        self._record(bus.key_event(self.opts.prefix), payload)
        log.info("event %d at mission time %.2f s: %s", event, now - start, reason)

    def _start(self, now: float, reason: str) -> None:
        """Caller holds _lock."""
        self._set_meta(start_stamp=now)
        self._event(bus.EVENT_START, reason, now)

    def _heartbeat(self, now: float) -> None:
        self._hb_seq += 1
        state = bus.STATE_STOPPING if self._stop.is_set() else bus.STATE_RUNNING
        hb = bus.Heartbeat(bus.NO_ROBOT, self._hb_seq, now, bus.ROLE_SERVER, state,
                           int((time.monotonic() - self._started_wall) * 1000) & 0xFFFFFFFF,
                           self.epoch)
        self._hb_pub.put(hb.encode())

    # --- the step ---------------------------------------------------------------------------
    def do_step(self, now: float) -> StepResult:
        rc = self.cfg.records
        with self._lock:
            poses = self.engine.footprint_poses(now)
            self.jfeed.append("log_step", self.engine.step_count + 1, now, poses)
            r = self.engine.step(poses=poses, now=now)
            headings = [(rid, x, z, self.engine.poses[rid].heading) for rid, x, z in poses]
            if r.completed_now and self.complete_stamp is None:
                self._set_meta(complete_stamp=now)
                self._event(bus.EVENT_COMPLETE, f"explored {r.explored_fraction:.1%} at step "
                            f"{r.step}", now)
            # Right after a step nothing is pending, so the state is a consistent checkpoint.
            # A dropped journal record (queue full) is healed by the next one.
            if (rc.checkpoint_every_steps and r.step % rc.checkpoint_every_steps == 0) \
                    or self.jfeed.needs_checkpoint:
                self.jfeed.checkpoint(self.engine.state_arrays(), self._checkpoint_meta())
            else:
                self.jfeed.maybe_sync()
            snap = snapshot_state(self.engine) \
                if rc.snapshot_every_steps and r.step % rc.snapshot_every_steps == 0 else None
        start = self.start_stamp if self.start_stamp is not None else now
        self._write(self.records.step, r, now, now - start, headings, bulk=True)
        if self.mcap is not None:
            for rid, x, z, h in headings:
                self.recorder.put("mcap", self.mcap.pose, rid, x, z, h, now, bulk=True)
        if snap is not None:
            self._write(self.records.snapshot_arrays, snap, now, size=snap["p"].nbytes)
            self.write_metrics(now)      # a killed server still leaves recent metrics
        if rc.report_every_steps and r.step % rc.report_every_steps == 0:
            # The live metrics screen is for people watching: drawn at most once per
            # LIVE_REPORT_MIN_WALL_S of wall time (matplotlib costs ~0.5 CPU s a figure, which
            # at x10 every 100 steps was most of the server's CPU). series.csv keeps every step.
            wall = time.monotonic()
            if wall - self._last_live_report >= LIVE_REPORT_MIN_WALL_S:
                self._last_live_report = wall
                self._report_async(f"metrics-step-{r.step:06d}")
        return r

    def _checkpoint_meta(self) -> dict:
        return dict(self.meta, map_seq=self._map_seq,
                    obs_seq={str(r): t.state() for r, t in self._obs_seq.items() if t.state()},
                    obs_seq_counts={k: self._obs_count(k) for k in OBS_SEQ_COUNTS},
                    obs_resends_applied=self.obs_resends_applied,
                    rejects=self.reject_counts())

    _last_live_report = -math.inf
    _stop_requested = ""

    def _report_async(self, name: str) -> None:
        if self._report_thread is not None and self._report_thread.is_alive():
            return   # never queue reports behind a slow one
        self._report_thread = threading.Thread(target=self._report, args=(name,), daemon=True)
        self._report_thread.start()

    def _report(self, name: str) -> None:
        try:
            from . import report   # matplotlib only when a report is drawn
            report.regenerate(self.records.dir, name)
        except Exception:
            log.exception("report %s failed", name)

    # --- main loop --------------------------------------------------------------------------
    def stop(self, reason: str = "") -> None:
        self.exit_reason = self.exit_reason or reason
        self._stop.set()

    def request_stop(self, reason: str) -> None:
        """For signal handlers: a plain assignment, no lock (a handler that took the stop
        Event's lock could deadlock the main thread inside it); run() acts on it within 0.1 s."""
        self._stop_requested = reason

    def run(self) -> str:
        """Step until stopped, completed (with exit_on_complete) or the time limit; returns the
        reason. Times are mission seconds."""
        sc = self.cfg.server
        now = self.clock.now()
        next_step, next_map, next_hb, next_grid, next_ack = now, now, now, now, now
        while not self._stop.is_set():
            if self._stop_requested:
                self.stop(self._stop_requested)
                break
            now = self.clock.now()
            if self._disk_failed.is_set():
                self._abort_on_disk_error(now)
                break
            if self.start_stamp is None:
                next_step = now          # step 1 comes at the start, no backlog before it
            elif now >= next_step:
                r = self.do_step(now)
                next_step = max(next_step + 1.0 / sc.step_hz, now - 0.5)
                if r.completed_now and self.opts.exit_on_complete:
                    self.stop("complete")
                if (sc.time_limit_s > 0 and self.complete_stamp is None
                        and now - self.start_stamp >= sc.time_limit_s):
                    with self._lock:
                        self._event(bus.EVENT_ABORT, f"time limit {sc.time_limit_s:g} s", now)
                    self.stop("time_limit")
            if now >= next_map:
                self.publish_map()
                next_map = max(next_map + 1.0 / sc.map_rate_hz, now - 0.5)
            if self.mcap is not None and now >= next_grid:
                with self._lock:
                    occ = self.engine.grid.quantised()
                self.recorder.put("mcap", self.mcap.grid, occ, self.engine.grid.cell, now,
                                  size=occ.nbytes, bulk=True)
                next_grid = max(next_grid + 1.0 / self.cfg.records.mcap_grid_hz, now - 0.5)
            if now >= next_hb:
                self._heartbeat(now)
                next_hb = max(next_hb + 1.0 / sc.heartbeat_hz, now - 0.5)
            if now >= next_ack:
                self.publish_acks(now)
                next_ack = max(next_ack + ACK_MIN_INTERVAL_S, now - 0.5)
            wake = min(next_map, next_hb, next_ack,
                       next_step if self.start_stamp is not None else next_hb)
            self._stop.wait(max(0.0, min(self.clock.to_wall_interval(wake - self.clock.now()), 0.1)))
        return self.exit_reason

    def _abort_on_disk_error(self, now: float) -> None:
        """Recording failed (disk full, read-only ...): the records can no longer be trusted,
        so the mission stops; the abort event stops the robots like any other abort."""
        err = self.disk_error
        where = err.filename if err and err.filename else str(self.records.dir)
        if os.path.isdir(where):
            where = f"the run folder {where}"
        if len(where) > 110:
            where = "..." + where[-107:]
        why = f"disk error: {err.message if err else 'unknown'} writing {where}; records stopped"
        log.error("%s (%s)", why, err)
        with self._lock:
            self._event(bus.EVENT_ABORT, why, now)
        self.stop("disk_error")

    def close(self) -> None:
        """Final records: abort event if the run did not complete, final snapshot, metrics,
        report, a clean checkpoint, then the bus. After a disk error, metrics.json goes to the
        fallback folder (records.fallback_dir) instead, named in fallback_path."""
        now = self.clock.now()
        self._closing = True      # the final records wait for room in the queue
        self.jfeed.wait = CLOSE_DRAIN_S
        with self._lock:
            if self.start_stamp is not None and self.complete_stamp is None and \
                    self.exit_reason not in ("time_limit", "disk_error"):
                self._event(bus.EVENT_ABORT, f"server stopped ({self.exit_reason or 'stop'})", now)
            if self.engine.pending:
                self.jfeed.sync()     # keep the pending observations in the log
            else:
                self.jfeed.checkpoint(self.engine.state_arrays(), self._checkpoint_meta())
            snap = snapshot_state(self.engine)
        self._write(self.records.snapshot_arrays, snap, now, size=snap["p"].nbytes)
        self.write_metrics(now)
        drained = self.recorder.drain(CLOSE_DRAIN_S)
        if not drained:
            log.error("records still waiting for the disk after %.0f s: %d jobs not written",
                      CLOSE_DRAIN_S, self.recorder.queued())
        if self._report_thread is not None:
            self._report_thread.join(timeout=30)
        if self.cfg.records.report_final and drained and self.disk_error is None:
            self._report("final")
        if self.session is not None:
            try:
                self._heartbeat(now)
                for d in self._decls:
                    d.undeclare()
                self.session.close()
            except Exception:
                log.exception("closing the Zenoh session")
            self.session = None
        if self.mcap is not None:
            self.recorder.put("mcap", self.mcap.close, wait=CLOSE_DRAIN_S)
        self.jfeed.close()
        self._write(self.records.close)
        self.recorder.close(timeout=5.0 if drained else 0.5)
        if self.disk_error is not None:
            m = self._metrics(now)
            try:
                self.fallback_path = write_fallback(self.records.dir, "metrics.json",
                                                    json.dumps(m, indent=2, sort_keys=True))
                log.error("the run folder could not be written (%s): metrics written to %s",
                          self.disk_error, self.fallback_path)
            except OSError as e:
                log.error("the run folder could not be written (%s), nor the fallback: %s",
                          self.disk_error, e)

    def _metrics(self, now: float) -> dict:
        with self._lock:
            rec = self.recorder.stats()
            rec["mcap_skipped"] = dict(self.mcap.skipped) if self.mcap is not None else {}
            rec["journal_records_skipped"] = self.jfeed.skipped
            return build_metrics(engine=self.engine, telemetry=dict(self.telemetry),
                                 start_stamp=self.start_stamp, complete_stamp=self.complete_stamp,
                                 end_stamp=now, rejects=self.reject_counts(),
                                 extra={"observation_seq_gaps": self.obs_gaps,
                                        "observation_seq_jumps": self.obs_seq_jumps,
                                        "observation_seq_duplicates": self._obs_count("duplicates"),
                                        "observation_resends_applied": self.obs_resends_applied,
                                        "observation_sender_restarts": self.obs_restarts,
                                        "observation_seq_resyncs": self._obs_count("resyncs"),
                                        "observation_seq_collisions": self._obs_count("collisions"),
                                        "observation_seq_reverts": self._obs_count("reverts"),
                                        "observation_epoch_conflicts": self._obs_count("conflicts"),
                                        "observation_epoch_stale": self._obs_count("stale"),
                                        "observation_epoch_reclaims": self._obs_count("reclaims"),
                                        "pose_resyncs": self.plausible.pose_resyncs,
                                        "epoch": self.epoch,
                                        "heartbeat_senders_evicted": self.senders_evicted,
                                        "agent_events_on_run_key": self.agent_events_on_run_key,
                                        "exit_reason": self.exit_reason,
                                        "completion_fraction": self.cfg.coverage.completion,
                                        "update_model": self.cfg.update.model,
                                        "recording": rec})

    def write_metrics(self, now: float) -> dict:
        """Build the metrics now and queue metrics.json for the writer thread."""
        m = self._metrics(now)
        self._write(self.records.write_metrics, m)
        return m
