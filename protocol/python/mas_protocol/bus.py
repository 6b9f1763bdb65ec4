"""Codec of the Zenoh bus payloads (protocol/bus.md, layout version 2): one dataclass per
payload with .encode(), one strict decode() that rejects with a reason, and the key helpers.

Every payload carries its sender's `epoch` (the incarnation of the sending process, chosen at
start-up) in the 8-byte header. A message built without one gets PROCESS_EPOCH, chosen once per
process; a sender with several incarnations in one process (a restarted server object in a
test) passes its own from new_epoch()."""
from __future__ import annotations

import math
import secrets
import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from .errors import RejectedInput

VERSION = 2
HEADER_SIZE = 8
NO_ROBOT = 0xFFFF
MAX_MAP_CELLS = 2048 * 2048
MAX_OBS_ENTRIES = 256
MAX_REASON_BYTES = 255
# zlib level of encoded maps: part of the golden bytes (decoders accept any valid stream);
# level 1 compresses a thesis-size map ~7x faster than level 6 for ~25% more bytes.
ZLIB_LEVEL = 1
REASONS = ("bad_kind", "bad_version", "bad_size", "bad_value")

SENSOR_PROX, SENSOR_CAMERA, SENSOR_FREE = 1, 2, 3
EVENT_START, EVENT_COMPLETE, EVENT_ABORT, EVENT_ROBOT_DROPPED, EVENT_ESCAPE, EVENT_CAMERA_OFF = 1, 2, 3, 4, 5, 6
MODE_IDLE, MODE_PLANNER, MODE_AVOID, MODE_SAFETY_STOP, MODE_DONE, MODE_ESCAPE = 0, 1, 2, 3, 4, 5
LINK_DOWN, LINK_UP, LINK_RECONNECTING = 0, 1, 2
STOP_POSE_STALE, STOP_LINK_DOWN, STOP_RUN_COMPLETE, STOP_NO_MAP = 1, 2, 4, 8
ROLE_AGENT, ROLE_SERVER, ROLE_BRIDGE, ROLE_HIL, ROLE_CLI = 1, 2, 3, 4, 5
ROLES = {"agent": ROLE_AGENT, "server": ROLE_SERVER, "bridge": ROLE_BRIDGE, "hil": ROLE_HIL,
         "cli": ROLE_CLI}
STATE_STARTING, STATE_RUNNING, STATE_DEGRADED, STATE_STOPPING = 0, 1, 2, 3
TRACK_OK, TRACK_STALE, TRACK_UNTRACKED, TRACK_NEVER_SEEN, TRACK_RATE = 0, 1, 2, 3, 4
ENCODING_RAW, ENCODING_ZLIB = 0, 1
PLANE_OCCUPANCY, PLANE_VISITS = 1, 2


def new_epoch() -> int:
    """A fresh sender epoch: 32 random bits, never 0 (0 is what a sender that sets none would
    look like in a hand-made payload)."""
    return secrets.randbits(32) or 1


PROCESS_EPOCH = new_epoch()


def process_epoch() -> int:
    return PROCESS_EPOCH


class DecodeError(RejectedInput):
    """A rejected payload: `reason` is one of REASONS (count by it), `detail` is for the log."""


class EncodeError(ValueError):
    """A message that cannot be encoded (a value out of its layout's range)."""


class _Invalid(Exception):
    def __init__(self, reason: str, detail: str):
        self.reason, self.detail = reason, detail


def _check(cond: bool, detail: str, reason: str = "bad_value") -> None:
    if not cond:
        raise _Invalid(reason, detail)


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise _Invalid("bad_value", f"{name} is not finite ({v})")


def _robot(robot_id: int, allow_none: bool) -> None:
    _check(allow_none or robot_id != NO_ROBOT, "robot_id 0xFFFF where a robot is required")


def _pack(fmt: str, *args) -> bytes:
    try:
        return struct.pack(fmt, *args)
    except (struct.error, OverflowError) as e:  # OverflowError: a float32 field beyond 3.4e38
        raise EncodeError(f"value out of range for the layout: {e}") from None


def _header(kind: str, robot_id: int, epoch: int) -> bytes:
    return _pack("<cBHI", kind.encode(), VERSION, robot_id, epoch)


def _encoded(msg) -> bytes:
    try:
        msg._validate()
    except _Invalid as e:
        raise EncodeError(f"{type(msg).__name__}: {e.detail}") from None
    return msg._body()


@dataclass
class Pose:
    """Tracked pose of one robot (kind P, 44 bytes). x, z cm in the arena frame; heading rad
    in [-pi, pi); source_time s on the mocap clock; stamp s on the mission clock."""
    robot_id: int
    seq: int
    source_time: float
    stamp: float
    x: float
    z: float
    heading: float
    tracking_valid: bool
    epoch: int = field(default_factory=process_epoch)
    KIND = "P"
    _FMT = "<8xIddfffB3x"

    def _validate(self):  # on decode; encode_pose checks the same on encode
        _robot(self.robot_id, False)
        _finite("pose", self.source_time, self.stamp, self.x, self.z, self.heading)

    def encode(self) -> bytes:
        return encode_pose(self.robot_id, self.seq, self.source_time, self.stamp, self.x, self.z,
                           self.heading, self.tracking_valid, self.epoch)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) == 44, f"pose is {len(b)} bytes, want 44", "bad_size")
        seq, st, stamp, x, z, h, flags = struct.unpack(cls._FMT, b)
        return cls(robot_id, seq, st, stamp, x, z, h, bool(flags & 1), epoch)


_POSE = struct.Struct("<cBHIIddfffB3x")
_POSE_KIND = b"P"


def encode_pose(robot_id: int, seq: int, source_time: float, stamp: float, x: float, z: float,
                heading: float, tracking_valid: bool, epoch: int | None = None) -> bytes:
    """Pose.encode without building the dataclass: the tracking bridge's per-sample path (one
    precompiled layout, the same checks and bytes; epoch None is PROCESS_EPOCH). Raises
    EncodeError."""
    isfinite = math.isfinite
    if not (isfinite(source_time) and isfinite(stamp) and isfinite(x) and isfinite(z)
            and isfinite(heading)):
        raise EncodeError(f"Pose: pose is not finite ({source_time}, {stamp}, {x}, {z}, {heading})")
    if robot_id == NO_ROBOT:
        raise EncodeError("Pose: robot_id 0xFFFF where a robot is required")
    try:
        return _POSE.pack(_POSE_KIND, VERSION, robot_id, PROCESS_EPOCH if epoch is None else epoch,
                          seq, source_time, stamp, x, z, heading, 1 if tracking_valid else 0)
    except (struct.error, OverflowError) as e:
        raise EncodeError(f"value out of range for the layout: {e}") from None


def quantise(p) -> np.ndarray:
    """Occupancy probabilities 0..1 -> map bytes q = round(p * 254) (half away from zero),
    clipped to 0..254; raises ValueError on non-finite input."""
    a = np.asarray(p, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError("occupancy probabilities must be finite")
    return np.floor(np.clip(a, 0.0, 1.0) * 254.0 + 0.5).astype(np.uint8)


def dequantise(q) -> np.ndarray:
    """Map bytes 0..254 -> probabilities (float32): q / 254."""
    return (np.asarray(q, dtype=np.float32) / np.float32(254.0)).astype(np.float32)


@dataclass(eq=False)
class MapMsg:
    """Shared occupancy map (kind M). rows cells along x, cols along z, cell_size cm,
    origin cm = arena position of the corner of cell (0,0); occupancy uint8 rows x cols,
    0..254 (see quantise); visits uint8 rows x cols (saturated) or None; encoding 0 raw,
    1 zlib."""
    seq: int
    stamp: float
    rows: int
    cols: int
    cell_size: float
    origin_x: float
    origin_z: float
    coverage_count: int
    explored_fraction: float
    step: int
    occupancy: np.ndarray
    visits: np.ndarray | None = None
    encoding: int = ENCODING_ZLIB
    epoch: int = field(default_factory=process_epoch)
    KIND = "M"
    _FMT = "<8xIdHHfffHBBfII"

    @property
    def planes(self) -> int:
        return PLANE_OCCUPANCY | (PLANE_VISITS if self.visits is not None else 0)

    def __eq__(self, other):
        if not isinstance(other, MapMsg):
            return NotImplemented
        same = [getattr(self, k) == getattr(other, k) for k in
                ("epoch", "seq", "stamp", "rows", "cols", "cell_size", "origin_x", "origin_z",
                 "coverage_count", "explored_fraction", "step", "encoding")]
        if not all(same) or not np.array_equal(self.occupancy, other.occupancy):
            return False
        if (self.visits is None) != (other.visits is None):
            return False
        return self.visits is None or np.array_equal(self.visits, other.visits)

    def _validate(self):
        _finite("map", self.stamp, self.cell_size, self.origin_x, self.origin_z,
                self.explored_fraction)
        _check(self.cell_size > 0, f"cell_size {self.cell_size} <= 0")
        _check(0.0 <= self.explored_fraction <= 1.0,
               f"explored_fraction {self.explored_fraction} outside 0..1")
        _check(self.encoding in (ENCODING_RAW, ENCODING_ZLIB), f"encoding {self.encoding}")
        _check(self.rows > 0 and self.cols > 0, f"empty map {self.rows} x {self.cols}")
        _check(self.rows * self.cols <= MAX_MAP_CELLS,
               f"{self.rows} x {self.cols} cells exceed {MAX_MAP_CELLS}", "bad_size")
        for name, plane in (("occupancy", self.occupancy), ("visits", self.visits)):
            if plane is None and name == "visits":
                continue
            _check(isinstance(plane, np.ndarray) and plane.dtype == np.uint8
                   and plane.shape == (self.rows, self.cols),
                   f"{name} must be uint8 of shape ({self.rows}, {self.cols})", "bad_size")
        _check(int(self.occupancy.max()) <= 254, "occupancy value 255")

    def _body(self):
        data = np.ascontiguousarray(self.occupancy).tobytes()
        if self.visits is not None:
            data += np.ascontiguousarray(self.visits).tobytes()
        if self.encoding == ENCODING_ZLIB:
            data = zlib.compress(data, ZLIB_LEVEL)
        return _header("M", NO_ROBOT, self.epoch) + _pack(
            "<IdHHfffHBBfII", self.seq, self.stamp, self.rows, self.cols, self.cell_size,
            self.origin_x, self.origin_z, self.coverage_count, self.encoding, self.planes,
            self.explored_fraction, self.step, len(data)) + data

    def encode(self) -> bytes:
        return _encoded(self)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) >= 52, f"map is {len(b)} bytes, want at least 52", "bad_size")
        (seq, stamp, rows, cols, cell, ox, oz, cov, enc, planes, frac, step,
         data_len) = struct.unpack(cls._FMT, b[:52])
        _check(robot_id == NO_ROBOT, f"map robot_id {robot_id}, want 0xFFFF")
        _check(data_len == len(b) - 52, f"data_len {data_len} but {len(b) - 52} bytes follow",
               "bad_size")
        _check(planes in (1, 3), f"planes {planes} (bit0 must be set, only bit1 optional)")
        _check(enc in (ENCODING_RAW, ENCODING_ZLIB), f"encoding {enc}")
        cells = rows * cols
        _check(0 < cells <= MAX_MAP_CELLS, f"{rows} x {cols} cells (1..{MAX_MAP_CELLS})",
               "bad_size")
        want = cells * (2 if planes & PLANE_VISITS else 1)
        data = b[52:]
        if enc == ENCODING_ZLIB:
            data = _inflate(data, want)
        _check(len(data) == want, f"planes hold {len(data)} bytes, want {want}", "bad_size")
        occ = np.frombuffer(data, np.uint8, cells).reshape(rows, cols).copy()
        visits = None
        if planes & PLANE_VISITS:
            visits = np.frombuffer(data, np.uint8, cells, cells).reshape(rows, cols).copy()
        return cls(seq, stamp, rows, cols, cell, ox, oz, cov, frac, step, occ, visits, enc, epoch)


def _inflate(data: bytes, want: int) -> bytes:
    """Inflate at most want + 1 bytes (a zlib bomb cannot blow memory up)."""
    d = zlib.decompressobj()
    try:
        out = d.decompress(data, want + 1)
    except zlib.error as e:
        raise _Invalid("bad_value", f"corrupt zlib data: {e}") from None
    _check(len(out) <= want, f"zlib data inflates beyond {want} bytes", "bad_size")
    _check(d.eof, "truncated zlib data")
    _check(not d.unused_data, f"{len(d.unused_data)} bytes after the zlib stream", "bad_size")
    return out


@dataclass
class MapRequest:
    """Optional payload of a query on <p>/map/current (kind Q, 12 bytes); planes bit1 asks
    for the visit plane."""
    robot_id: int = NO_ROBOT
    planes: int = PLANE_VISITS
    epoch: int = field(default_factory=process_epoch)
    KIND = "Q"

    def _validate(self):
        _check(0 <= self.planes <= 3, f"planes {self.planes} (bits 0 and 1 only)")

    def _body(self):
        return _header("Q", self.robot_id, self.epoch) + _pack("<B3x", self.planes)

    def encode(self) -> bytes:
        return _encoded(self)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) == 12, f"map request is {len(b)} bytes, want 12", "bad_size")
        return cls(robot_id, b[8], epoch)


@dataclass
class ObsEntry:
    """One sensed cell: sensor SENSOR_*, index (IR 0..7, else 0), x, z cm arena frame."""
    sensor: int
    index: int
    x: float
    z: float


@dataclass
class Observation:
    """Cells sensed by one agent in one control step (kind O, 20 + 12 * count bytes)."""
    robot_id: int
    seq: int
    stamp: float
    entries: list = field(default_factory=list)
    epoch: int = field(default_factory=process_epoch)
    KIND = "O"

    def _validate(self):
        _robot(self.robot_id, False)
        _finite("stamp", self.stamp)
        _check(len(self.entries) <= MAX_OBS_ENTRIES,
               f"{len(self.entries)} entries, at most {MAX_OBS_ENTRIES}", "bad_size")
        for i, e in enumerate(self.entries):
            _check(e.sensor in (SENSOR_PROX, SENSOR_CAMERA, SENSOR_FREE),
                   f"entry {i}: sensor {e.sensor}")
            top = 7 if e.sensor == SENSOR_PROX else 0
            _check(0 <= e.index <= top, f"entry {i}: index {e.index} for sensor {e.sensor}")
            _finite(f"entry {i}", e.x, e.z)

    def _body(self):
        out = [_header("O", self.robot_id, self.epoch), _pack("<Id", self.seq, self.stamp)]
        out += [_pack("<BB2xff", e.sensor, e.index, e.x, e.z) for e in self.entries]
        return b"".join(out)

    def encode(self) -> bytes:
        return _encoded(self)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) >= 20 and (len(b) - 20) % 12 == 0,
               f"observation is {len(b)} bytes, want 20 + 12 * count", "bad_size")
        count = (len(b) - 20) // 12
        _check(count <= MAX_OBS_ENTRIES, f"{count} entries, at most {MAX_OBS_ENTRIES}",
               "bad_size")
        seq, stamp = struct.unpack_from("<Id", b, 8)
        entries = [ObsEntry(*struct.unpack_from("<BB2xff", b, 20 + 12 * i)) for i in range(count)]
        return cls(robot_id, seq, stamp, entries, epoch)


@dataclass
class Telemetry:
    """One control step of one agent (kind T, 68 bytes): wheel distances cm, headings rad,
    wheel speeds steps/s, mode MODE_*, link LINK_*, stop_reason STOP_* bits, counters,
    path_length cm."""
    robot_id: int
    seq: int
    stamp: float
    dist_left: float
    dist_right: float
    heading_cmd: float
    heading: float
    speed_left: int
    speed_right: int
    mode: int
    link: int
    stop_reason: int
    steps: int
    prox_detections: int
    image_detections: int
    images: int
    link_errors: int
    path_length: float
    epoch: int = field(default_factory=process_epoch)
    KIND = "T"
    _FMT = "<8xIdffffhhBBHIIIIIf"

    def _validate(self):
        _robot(self.robot_id, False)
        _finite("telemetry", self.stamp, self.dist_left, self.dist_right, self.heading_cmd,
                self.heading, self.path_length)
        _check(0 <= self.mode <= MODE_ESCAPE, f"mode {self.mode}")
        _check(0 <= self.link <= LINK_RECONNECTING, f"link {self.link}")
        _check(0 <= self.stop_reason <= 15, f"stop_reason bits {self.stop_reason:#x}")

    def _body(self):
        return _header("T", self.robot_id, self.epoch) + _pack(
            "<IdffffhhBBHIIIIIf", self.seq, self.stamp, self.dist_left, self.dist_right,
            self.heading_cmd, self.heading, self.speed_left, self.speed_right, self.mode,
            self.link, self.stop_reason, self.steps, self.prox_detections,
            self.image_detections, self.images, self.link_errors, self.path_length)

    def encode(self) -> bytes:
        return _encoded(self)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) == 68, f"telemetry is {len(b)} bytes, want 68", "bad_size")
        return cls(robot_id, *struct.unpack(cls._FMT, b), epoch=epoch)


@dataclass
class Heartbeat:
    """Liveness of one process (kind H, 28 bytes): role ROLE_*, state STATE_*, uptime ms."""
    robot_id: int
    seq: int
    stamp: float
    role: int
    state: int
    uptime_ms: int
    epoch: int = field(default_factory=process_epoch)
    KIND = "H"
    _FMT = "<8xIdBB2xI"

    def _validate(self):
        _finite("stamp", self.stamp)
        _check(ROLE_AGENT <= self.role <= ROLE_CLI, f"role {self.role}")
        _check(0 <= self.state <= STATE_STOPPING, f"state {self.state}")

    def _body(self):
        return _header("H", self.robot_id, self.epoch) + _pack("<IdBB2xI", self.seq, self.stamp, self.role,
                                                   self.state, self.uptime_ms)

    def encode(self) -> bytes:
        return _encoded(self)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) == 28, f"heartbeat is {len(b)} bytes, want 28", "bad_size")
        return cls(robot_id, *struct.unpack(cls._FMT, b), epoch=epoch)


@dataclass
class Event:
    """Run lifecycle event (kind E, 36 + reason bytes): event EVENT_*, mission_time s since
    start, reason UTF-8 of at most 255 bytes; robot_id = dropped robot or NO_ROBOT."""
    robot_id: int
    seq: int
    stamp: float
    mission_time: float
    explored_fraction: float
    event: int
    reason: str = ""
    epoch: int = field(default_factory=process_epoch)
    KIND = "E"

    def _validate(self):
        _finite("event", self.stamp, self.mission_time, self.explored_fraction)
        _check(0.0 <= self.explored_fraction <= 1.0,
               f"explored_fraction {self.explored_fraction} outside 0..1")
        _check(EVENT_START <= self.event <= EVENT_CAMERA_OFF, f"event {self.event}")
        n = len(self.reason.encode("utf-8"))
        _check(n <= MAX_REASON_BYTES, f"reason is {n} bytes, at most {MAX_REASON_BYTES}",
               "bad_size")

    def _body(self):
        r = self.reason.encode("utf-8")
        return _header("E", self.robot_id, self.epoch) + _pack(
            "<IddfBxH", self.seq, self.stamp, self.mission_time, self.explored_fraction,
            self.event, len(r)) + r

    def encode(self) -> bytes:
        return _encoded(self)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) >= 36, f"event is {len(b)} bytes, want at least 36", "bad_size")
        seq, stamp, mt, frac, ev, n = struct.unpack_from("<IddfBxH", b, 8)
        _check(n <= MAX_REASON_BYTES, f"reason_len {n}, at most {MAX_REASON_BYTES}", "bad_size")
        _check(len(b) == 36 + n, f"event is {len(b)} bytes, reason_len says {36 + n}",
               "bad_size")
        try:
            reason = b[36:].decode("utf-8")
        except UnicodeDecodeError as e:
            raise _Invalid("bad_value", f"reason is not UTF-8: {e}") from None
        return cls(robot_id, seq, stamp, mt, frac, ev, reason, epoch)


@dataclass
class TrackingStatus:
    """Tracking health of one body (kind S, 36 bytes): rate_hz over the last second, age s
    since the last valid pose, state TRACK_*, rejected poses since start."""
    robot_id: int
    seq: int
    stamp: float
    rate_hz: float
    age: float
    state: int
    rejected: int
    epoch: int = field(default_factory=process_epoch)
    KIND = "S"
    _FMT = "<8xIdffB3xI"

    def _validate(self):
        _robot(self.robot_id, False)
        _finite("tracking", self.stamp, self.rate_hz, self.age)
        _check(0 <= self.state <= TRACK_RATE, f"state {self.state}")

    def _body(self):
        return _header("S", self.robot_id, self.epoch) + _pack("<IdffB3xI", self.seq, self.stamp,
                                                   self.rate_hz, self.age, self.state,
                                                   self.rejected)

    def encode(self) -> bytes:
        return _encoded(self)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) == 36, f"tracking status is {len(b)} bytes, want 36", "bad_size")
        return cls(robot_id, *struct.unpack(cls._FMT, b), epoch=epoch)


ACK_WINDOW = 256    # seqs after next_seq an acknowledgement's bitmap covers (32 bytes)


@dataclass
class ObsAck:
    """The state server's acknowledgement of one robot's observations (kind A, 60 bytes):
    every seq of the agent epoch `obs_epoch` before `next_seq` has been applied and journaled,
    and so has seq next_seq + 1 + i for each bit i set in `acked` (32 bytes, LSB first)."""
    robot_id: int
    seq: int
    stamp: float
    obs_epoch: int
    next_seq: int
    acked: bytes = bytes(ACK_WINDOW // 8)
    epoch: int = field(default_factory=process_epoch)
    KIND = "A"
    _FMT = "<8xIdII32s"

    def _validate(self):
        _robot(self.robot_id, False)
        _finite("stamp", self.stamp)
        _check(isinstance(self.acked, (bytes, bytearray)) and len(self.acked) == ACK_WINDOW // 8,
               f"acked must be {ACK_WINDOW // 8} bytes", "bad_size")

    def _body(self):
        return _header("A", self.robot_id, self.epoch) + _pack(
            "<IdII32s", self.seq, self.stamp, self.obs_epoch, self.next_seq, bytes(self.acked))

    def encode(self) -> bytes:
        return _encoded(self)

    def covers(self, obs_epoch: int, seq: int) -> bool:
        """Whether this acknowledges observation (obs_epoch, seq)."""
        if obs_epoch != self.obs_epoch:
            return False
        behind = (self.next_seq - seq) % (1 << 32)
        if 1 <= behind < (1 << 31):
            return True
        i = (seq - self.next_seq - 1) % (1 << 32)
        return i < ACK_WINDOW and bool(self.acked[i // 8] >> (i % 8) & 1)

    @classmethod
    def _decode(cls, b: bytes, robot_id: int, epoch: int):
        _check(len(b) == 60, f"observation ack is {len(b)} bytes, want 60", "bad_size")
        return cls(robot_id, *struct.unpack(cls._FMT, b), epoch=epoch)


def ack_bitmap(next_seq: int, acked_seqs) -> bytes:
    """The `acked` bytes of an ObsAck: the bits of the seqs in acked_seqs that lie within
    ACK_WINDOW after next_seq (others are left out)."""
    b = bytearray(ACK_WINDOW // 8)
    for s in acked_seqs:
        i = (s - next_seq - 1) % (1 << 32)
        if i < ACK_WINDOW:
            b[i // 8] |= 1 << (i % 8)
    return bytes(b)


_CLASSES = (Pose, MapMsg, MapRequest, Observation, Telemetry, Heartbeat, Event, TrackingStatus,
            ObsAck)
BY_KIND = {c.KIND: c for c in _CLASSES}
# Names used by `expect` and by the vector files (`bus.<name>`).
NAMES = {"pose": Pose, "map": MapMsg, "map_request": MapRequest, "obs": Observation,
         "telemetry": Telemetry, "heartbeat": Heartbeat, "event": Event,
         "tracking": TrackingStatus, "obs_ack": ObsAck}


def _expected_class(expect):
    if expect is None:
        return None
    if isinstance(expect, type) and expect in _CLASSES:
        return expect
    name = str(expect)
    name = name[4:] if name.startswith("bus.") else name
    cls = NAMES.get(name) or BY_KIND.get(name)
    if cls is None:
        raise ValueError(f"unknown expected payload {expect!r}; one of {sorted(NAMES)}")
    return cls


def decode(payload: bytes, expect=None):
    """Decode one payload. `expect` (a name of NAMES such as "pose", "bus.pose", a kind letter
    or a class) makes any other kind a bad_kind. Raises DecodeError, never anything else for
    bad bytes."""
    cls = _expected_class(expect)
    b = bytes(payload)
    if len(b) < 1:
        raise DecodeError("bad_size", "empty payload")
    kind = chr(b[0])
    actual = BY_KIND.get(kind)
    if actual is None or (cls is not None and actual is not cls):
        want = f", want {cls.KIND!r}" if cls is not None else ""
        raise DecodeError("bad_kind", f"kind {b[0]:#04x}{want}")
    if len(b) < 2:
        raise DecodeError("bad_size", "payload shorter than its header")
    if b[1] != VERSION:
        old = " (version 1 has no sender epoch: that sender predates protocol/bus.md layout 2)" \
            if b[1] == 1 else ""
        raise DecodeError("bad_version",
                          f"{actual.__name__} layout version {b[1]}, want {VERSION}{old}")
    if len(b) < HEADER_SIZE:
        raise DecodeError("bad_size", "payload shorter than its header")
    robot_id, epoch = struct.unpack_from("<HI", b, 2)
    try:
        msg = actual._decode(b, robot_id, epoch)
        msg._validate()
    except _Invalid as e:
        raise DecodeError(e.reason, f"{actual.__name__}: {e.detail}") from None
    return msg


def _key(prefix: str, *parts) -> str:
    prefix = prefix.rstrip("/")
    if not prefix:
        raise ValueError("empty bus prefix")
    return "/".join([prefix, *map(str, parts)])


def key_pose(prefix: str, robot_id) -> str:
    return _key(prefix, "pose", robot_id)


def key_map(prefix: str) -> str:
    return _key(prefix, "map")


def key_map_current(prefix: str) -> str:
    return _key(prefix, "map", "current")


def key_obs(prefix: str, robot_id) -> str:
    return _key(prefix, "obs", robot_id)


def key_telemetry(prefix: str, robot_id) -> str:
    return _key(prefix, "telemetry", robot_id)


def key_heartbeat(prefix: str, role: str, id) -> str:
    if role not in ROLES and role not in ("*", "**"):
        raise ValueError(f"unknown heartbeat role {role!r}; one of {sorted(ROLES)}")
    return _key(prefix, "heartbeat", role) if role == "**" else _key(prefix, "heartbeat", role, id)


def key_event(prefix: str) -> str:
    return _key(prefix, "event")


def key_event_last(prefix: str) -> str:
    return _key(prefix, "event", "last")


def key_event_agent(prefix: str, robot_id) -> str:
    """An agent host's own events (escape, camera off): `<p>/event/agent/<robot_id>`."""
    return _key(prefix, "event", "agent", robot_id)


AGENT_EVENTS = frozenset({EVENT_ESCAPE, EVENT_CAMERA_OFF})


def agent_event_error(prefix: str, key: str, ev: Event) -> str | None:
    """Why an event received on `key` under `<p>/event/agent/` may not be taken (None if it
    may): only an agent's own escapes and camera-off events travel there, with the robot_id of
    the key, so an agent allowed to publish that key can neither speak for another robot nor
    send a run event (protocol/bus.md)."""
    head = _key(prefix, "event", "agent") + "/"
    rid = key[len(head):] if key.startswith(head) else ""
    if not (rid.isdigit() and len(rid) <= 5 and int(rid) < NO_ROBOT):
        return f"{key[:80]!r} is not an agent's event key"
    if ev.robot_id != int(rid):
        return f"{key}: robot_id {ev.robot_id} does not match the key"
    if ev.event not in AGENT_EVENTS:
        return f"{key}: event {ev.event} is a run event, not an agent's"
    return None


def key_tracking(prefix: str, robot_id) -> str:
    return _key(prefix, "tracking", robot_id)


def key_obs_ack(prefix: str, robot_id) -> str:
    """The state server's acknowledgement of robot_id's observations: `<p>/ack/obs/<id>`."""
    return _key(prefix, "ack", "obs", robot_id)
