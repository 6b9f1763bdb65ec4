"""Offset between this process's mission clock and another host's (protocol/bus.md, "Clock
offset"): an NTP-style exchange of four timestamps over a Zenoh query on <p>/clock/<role>/<id>,
answered by the state server. Of a window of exchanges, the one with the smallest round trip
gives the estimate (its error is at most half that round trip).

    offset = ((t2 - t1) + (t3 - t4)) / 2      remote clock minus local clock, s
    delay  = (t4 - t1) - (t3 - t2)             round trip spent on the network, s

t1 and t4 are the asker's mission clock at send and receipt, t2 and t3 the responder's at
receipt and reply. A pose stamped on the responder's machine is `(local_now + offset) - stamp`
old. The C++ counterpart (the agent host) is host/agent_host/app/src/clock_offset.hpp.
"""
from __future__ import annotations

import math
import struct
import threading
from collections import deque
from dataclasses import dataclass, field

from . import bus
from .bus import DecodeError

VERSION = 1                 # layout version of the two clock payloads
KIND_REQUEST, KIND_REPLY = "C", "R"
REQUEST_SIZE, REPLY_SIZE = 16, 32
_REQUEST = struct.Struct("<cBHId")
_REPLY = struct.Struct("<cBHIddd")

# Defaults shared with the agent host (protocol/bus.md, "Clock offset").
WINDOW = 8                  # exchanges an estimate is the best of
MAX_AGE_S = 10.0            # mission s without a reply after which the offset is unknown
MAX_DRIFT = 1e-3            # s/s: a faster change of the offset is reported as drifting
DRIFT_SPAN_S = 20.0         # mission s between the two estimates drift is measured over


def key_clock(prefix: str, role: str = "server", id: int = 0) -> str:
    if role not in bus.ROLES:
        raise ValueError(f"unknown clock role {role!r}; one of {sorted(bus.ROLES)}")
    return bus._key(prefix, "clock", role, id)


def _header(b: bytes, kind: str, size: int, what: str) -> None:
    if len(b) < 1:
        raise DecodeError("bad_size", f"{what}: empty payload")
    if chr(b[0]) != kind:
        raise DecodeError("bad_kind", f"{what}: kind {b[0]:#04x}, want {kind!r}")
    if len(b) < 2:
        raise DecodeError("bad_size", f"{what}: shorter than its header")
    if b[1] != VERSION:
        raise DecodeError("bad_version", f"{what}: layout version {b[1]}, want {VERSION}")
    if len(b) != size:
        raise DecodeError("bad_size", f"{what}: {len(b)} bytes, want {size}")


def _finite(what: str, *values: float) -> None:
    if not all(math.isfinite(v) for v in values):
        raise DecodeError("bad_value", f"{what}: a time is not finite {values}")


@dataclass
class ClockRequest:
    """Query payload on <p>/clock/<role>/<id> (kind C, 16 bytes): t1 = asker's mission clock."""
    robot_id: int           # asking agent, or NO_ROBOT
    seq: int
    t1: float

    def encode(self) -> bytes:
        if not math.isfinite(self.t1):
            raise bus.EncodeError(f"ClockRequest: t1 is not finite ({self.t1})")
        try:
            return _REQUEST.pack(KIND_REQUEST.encode(), VERSION, self.robot_id, self.seq, self.t1)
        except (struct.error, OverflowError) as e:
            raise bus.EncodeError(f"value out of range for the layout: {e}") from None

    @classmethod
    def decode(cls, payload: bytes) -> "ClockRequest":
        b = bytes(payload)
        _header(b, KIND_REQUEST, REQUEST_SIZE, "clock request")
        _, _, rid, seq, t1 = _REQUEST.unpack(b)
        _finite("clock request", t1)
        return cls(rid, seq, t1)


@dataclass
class ClockReply:
    """Reply (kind R, 32 bytes): seq and t1 echoed, t2/t3 = responder's mission clock at
    receipt and at reply (t3 >= t2)."""
    robot_id: int           # echoed from the request
    seq: int
    t1: float
    t2: float
    t3: float

    def encode(self) -> bytes:
        if not all(math.isfinite(v) for v in (self.t1, self.t2, self.t3)) or self.t3 < self.t2:
            raise bus.EncodeError(f"ClockReply: times must be finite with t3 >= t2 ({self})")
        try:
            return _REPLY.pack(KIND_REPLY.encode(), VERSION, self.robot_id, self.seq, self.t1,
                               self.t2, self.t3)
        except (struct.error, OverflowError) as e:
            raise bus.EncodeError(f"value out of range for the layout: {e}") from None

    @classmethod
    def decode(cls, payload: bytes) -> "ClockReply":
        b = bytes(payload)
        _header(b, KIND_REPLY, REPLY_SIZE, "clock reply")
        _, _, rid, seq, t1, t2, t3 = _REPLY.unpack(b)
        _finite("clock reply", t1, t2, t3)
        if t3 < t2:
            raise DecodeError("bad_value", f"clock reply: t3 {t3} before t2 {t2}")
        return cls(rid, seq, t1, t2, t3)


@dataclass(frozen=True)
class Sample:
    """One exchange: offset = remote - local (s), delay = network round trip (s), at = t4."""
    offset: float
    delay: float
    at: float


def sample(t1: float, t2: float, t3: float, t4: float) -> Sample:
    return Sample(((t2 - t1) + (t3 - t4)) / 2.0, max(0.0, (t4 - t1) - (t3 - t2)), t4)


class OffsetEstimator:
    """Best-of-window offset with staleness and drift. Times are the local mission clock.
    Invariant: offset() is the lowest-delay sample of the last `window` (None when empty)."""

    def __init__(self, window: int = WINDOW, max_age_s: float = MAX_AGE_S,
                 max_drift: float = MAX_DRIFT, drift_span_s: float = DRIFT_SPAN_S):
        if window < 1 or not max_age_s > 0 or not max_drift > 0 or not drift_span_s > 0:
            raise ValueError("window >= 1 and max_age_s, max_drift, drift_span_s > 0")
        self.window, self.max_age_s = window, max_age_s
        self.max_drift, self.drift_span_s = max_drift, drift_span_s
        self._samples: deque[Sample] = deque(maxlen=window)
        self._history: deque[Sample] = deque()   # best estimate after each add, oldest first

    def add(self, s: Sample) -> None:
        self._samples.append(s)
        best = self.best()
        self._history.append(Sample(best.offset, best.delay, s.at))
        # Keep one estimate older than the span to measure drift against.
        while len(self._history) > 2 and self._history[1].at <= s.at - self.drift_span_s:
            self._history.popleft()

    def best(self) -> Sample | None:
        return min(self._samples, key=lambda x: x.delay) if self._samples else None

    def offset(self, now: float) -> float | None:
        """The estimate, or None when there is none or the newest reply is too old."""
        b = self.best()
        if b is None or now - self._samples[-1].at > self.max_age_s:
            return None
        return b.offset

    def drift(self) -> float | None:
        """s/s between the oldest kept estimate and the current one, once they are a span apart
        and differ by more than their uncertainty (half their round trips, plus 5 ms)."""
        if len(self._history) < 2:
            return None
        a, b = self._history[0], self._history[-1]
        if b.at - a.at < self.drift_span_s:
            return None
        if abs(b.offset - a.offset) <= (a.delay + b.delay) / 2.0 + 0.005:
            return 0.0
        return (b.offset - a.offset) / (b.at - a.at)

    def status(self, now: float) -> str:
        """"ok", "unknown" (no estimate, or stale) or "drifting"."""
        if self.offset(now) is None:
            return "unknown"
        d = self.drift()
        return "drifting" if d is not None and abs(d) > self.max_drift else "ok"


@dataclass
class OffsetResult:
    """What measure_offset found: offset (remote - local, s) and its round trip of the best
    exchange, or None when nothing answered; `error` says why."""
    offset: float | None
    delay: float | None
    samples: list[Sample] = field(default_factory=list)
    sent: int = 0
    error: str = ""

    @property
    def ok(self) -> bool:
        return self.offset is not None

    @property
    def uncertainty(self) -> float | None:
        """Bound on the error of `offset`: half the best round trip, s."""
        return None if self.delay is None else self.delay / 2.0


def _now_fn(clock):
    if clock is None:
        from .clock import MissionClock
        clock = MissionClock()
    return clock.now if hasattr(clock, "now") else clock


def exchange(session, key: str, seq: int, now, timeout: float = 1.0,
             robot_id: int = bus.NO_ROBOT) -> Sample:
    """One exchange with the responder on `key`. Raises TimeoutError when nothing answers,
    DecodeError on a bad reply."""
    import zenoh
    t1 = now()
    replies = session.get(key, payload=ClockRequest(robot_id, seq, t1).encode(), timeout=timeout,
                          consolidation=zenoh.ConsolidationMode.NONE)
    for r in replies:
        t4 = now()
        if r.ok is None:
            raise DecodeError("bad_value", f"error reply on {key}: {r.err.payload.to_bytes()!r}")
        rep = ClockReply.decode(r.ok.payload.to_bytes())
        if rep.seq != seq or rep.t1 != t1:
            continue  # a late reply to an earlier exchange
        return sample(t1, rep.t2, rep.t3, t4)
    raise TimeoutError(f"no clock reply on {key} within {timeout} s")


def measure_offset(session, prefix: str = "mas", role: str = "server", id: int = 0, count: int = WINDOW,
                   timeout: float = 1.0, clock=None, robot_id: int = bus.NO_ROBOT) -> OffsetResult:
    """Offset of the `role`/`id` process's mission clock (default: the state server) from this
    one's, the best of `count` exchanges by round trip. `clock` is a MissionClock or a
    callable (default: MissionClock() from the environment, as the other processes use).
    Never raises for a missing or misbehaving responder: the result says what went wrong."""
    now = _now_fn(clock)
    key = key_clock(prefix, role, id)
    res = OffsetResult(None, None)
    errors: list[str] = []
    for seq in range(count):
        res.sent += 1
        try:
            res.samples.append(exchange(session, key, seq, now, timeout, robot_id))
        except (TimeoutError, DecodeError) as e:
            errors.append(str(e))
    if res.samples:
        best = min(res.samples, key=lambda s: s.delay)
        res.offset, res.delay = best.offset, best.delay
    if errors:
        res.error = f"{len(errors)} of {count} exchanges failed: {errors[-1]}"
    return res


class ClockResponder:
    """Answers clock queries on <p>/clock/<role>/<id> with this process's mission clock.
    Bad requests are counted on `rejects` (a RejectCounter) and get no reply."""

    def __init__(self, session, prefix: str, clock, role: str = "server", id: int = 0,
                 rejects=None):
        self.key = key_clock(prefix, role, id)
        self._now = _now_fn(clock)
        self._rejects = rejects
        self.answered = 0
        self._lock = threading.Lock()
        self._queryable = session.declare_queryable(self.key, self._on_query)

    def _on_query(self, query) -> None:
        t2 = self._now()
        try:
            if query.payload is None:
                raise DecodeError("bad_size", "clock request: empty payload")
            req = ClockRequest.decode(query.payload.to_bytes())
        except DecodeError as e:
            if self._rejects is not None:
                self._rejects.reject(e.reason, str(e))
            return
        reply = ClockReply(req.robot_id, req.seq, req.t1, t2, max(t2, self._now())).encode()
        query.reply(self.key, reply)
        with self._lock:
            self.answered += 1

    def undeclare(self) -> None:
        self._queryable.undeclare()
