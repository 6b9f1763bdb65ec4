"""NatNet wire format (OptiTrack Motive), bitstream 3.x and 4.x: packets, server info, model
definitions and frames of data. Little-endian throughout; 4.1+ prefixes every data section
(and every model definition) with its byte count, which lets us skip what we do not use."""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

from mas_protocol.errors import RejectedInput

NAT_CONNECT, NAT_SERVERINFO, NAT_REQUEST, NAT_RESPONSE = 0, 1, 2, 3
NAT_REQUEST_MODELDEF, NAT_MODELDEF, NAT_FRAMEOFDATA = 4, 5, 7
NAT_KEEPALIVE, NAT_UNRECOGNIZED_REQUEST = 10, 100
RIGID_BODY = struct.Struct("<i3f4ffh")  # id, pos m, quat x,y,z,w, mean error m, params
RB_VALID = 0x01                  # rigid-body params: tracked in this frame
SUFFIX_MODELS_CHANGED = 0x02     # frame suffix params: tracked models changed
LABELED_MARKER_SIZE = 26         # id, pos, size, params, residual (3.0+)
HIRES = struct.Struct("<IIdQQQ")  # timecode, subframe, timestamp s, 3 x hi-res ticks


class ParseError(RejectedInput):
    """Malformed NatNet input; `reason` is the rejection counter's key."""


class Reader:
    """Bounds-checked cursor over a payload; running off the end is ParseError("truncated")."""

    def __init__(self, data: bytes, pos: int = 0, end: int | None = None):
        self.data, self.pos = data, pos
        self.end = len(data) if end is None else end

    def take(self, n: int) -> int:
        if n < 0 or self.pos + n > self.end:
            raise ParseError("truncated", f"need {n} bytes at {self.pos} of {self.end}")
        p = self.pos
        self.pos += n
        return p

    def unpack(self, st: struct.Struct):
        return st.unpack_from(self.data, self.take(st.size))

    def i32(self) -> int:
        return struct.unpack_from("<i", self.data, self.take(4))[0]

    def count(self, item_size: int) -> int:
        n = self.i32()
        if n < 0 or n * item_size > self.end - self.pos:
            raise ParseError("bad_count", f"count {n} of {item_size}-byte items at {self.pos}")
        return n

    def cstr(self) -> str:
        nul = self.data.find(b"\0", self.pos, self.end)
        if nul < 0:
            raise ParseError("truncated", "unterminated string")
        s = self.data[self.pos:nul].decode("utf-8", "replace")
        self.pos = nul + 1
        return s

    def sub(self) -> "Reader":
        """A section prefixed by its byte count (4.1+); the cursor moves past it."""
        n = self.i32()
        start = self.take(n)
        return Reader(self.data, start, start + n)


def split_packet(data: bytes) -> tuple[int, bytes]:
    if len(data) < 4:
        raise ParseError("truncated", f"{len(data)}-byte packet")
    msg_id, n = struct.unpack_from("<HH", data)
    if n > len(data) - 4:
        raise ParseError("truncated", f"packet says {n} payload bytes, has {len(data) - 4}")
    return msg_id, data[4:4 + n]


def packet(msg_id: int, payload: bytes = b"") -> bytes:
    return struct.pack("<HH", msg_id, len(payload)) + payload


def connect_payload(version: tuple[int, int]) -> bytes:
    """The SDK 4.x client's 270-byte NAT_CONNECT: "Ping", then the requested version."""
    out = bytearray(270)
    out[0:4] = b"Ping"
    out[265:269] = bytes((version[0], version[1], 0, 0))
    return bytes(out)


@dataclass
class ServerInfo:
    app_name: str
    app_version: tuple
    version: tuple[int, int]   # NatNet bitstream (major, minor)
    clock_hz: int
    data_port: int
    multicast: bool
    group: str


def parse_serverinfo(p: bytes) -> ServerInfo:
    if len(p) < 256 + 8 + 8 + 2 + 1 + 4:
        raise ParseError("truncated", f"server info of {len(p)} bytes")
    name = p[:256].split(b"\0", 1)[0].decode("utf-8", "replace")
    clock, port, mcast = struct.unpack_from("<QH?", p, 264)
    group = ".".join(str(b) for b in p[275:279])
    return ServerInfo(name, tuple(p[256:260]), (p[260], p[261]), clock, port, mcast, group)


@dataclass
class Frame:
    frame_no: int
    bodies: list = field(default_factory=list)  # (id, (x,y,z), (qx,qy,qz,qw), valid)
    timestamp: float = 0.0                       # s since the server software started
    models_changed: bool = False
    # Hi-res server ticks (NAT_SERVERINFO's clock_hz per second; 0 = not measured):
    mid_exposure: int = 0                        # cameras' mid-exposure (Ethernet cameras only)
    data_received: int = 0                       # camera data reached the server
    transmit: int = 0                            # the frame left the server

    def system_latency(self, clock_hz: int) -> float | None:
        """Seconds from mid-exposure (else from data received) to transmit, inside the mocap
        system (NatNet SDK "latency measurements"); None when the frame does not say."""
        start = self.mid_exposure or self.data_received
        if clock_hz <= 0 or not start or not self.transmit or self.transmit < start:
            return None
        return (self.transmit - start) / clock_hz


def parse_frame(p: bytes, version: tuple[int, int]) -> Frame:
    if version < (3, 0):
        raise ParseError("unsupported_version", f"NatNet {version[0]}.{version[1]}")
    v41 = version >= (4, 1)
    r = Reader(p)
    fr = Frame(r.i32())
    if v41:
        r.count(0), r.sub()                    # marker sets
        r.count(0), r.sub()                    # legacy unlabeled markers
        n = r.count(RIGID_BODY.size)
        rb = r.sub()
    else:
        for _ in range(r.count(5)):            # marker sets: name, count, xyz each
            r.cstr()
            r.take(12 * r.count(12))
        r.take(12 * r.count(12))               # legacy unlabeled markers
        n = r.count(RIGID_BODY.size)
        rb = r
    for _ in range(n):
        bid, x, y, z, qx, qy, qz, qw, _err, params = rb.unpack(RIGID_BODY)
        fr.bodies.append((bid, (x, y, z), (qx, qy, qz, qw), bool(params & RB_VALID)))
    if v41:
        for _ in range(5):                     # skeletons, assets, labeled markers, plates, devices
            r.count(0), r.sub()
    else:
        for _ in range(r.count(8)):            # skeletons: id, rigid bodies
            r.i32()
            r.take(RIGID_BODY.size * r.count(RIGID_BODY.size))
        r.take(LABELED_MARKER_SIZE * r.count(LABELED_MARKER_SIZE))
        for _ in range(2):                     # force plates, then devices: id, channels
            for _ in range(r.count(8)):
                r.i32()
                for _ in range(r.count(4)):
                    r.take(4 * r.count(4))
    _tc, _sub, fr.timestamp, fr.mid_exposure, fr.data_received, fr.transmit = r.unpack(HIRES)
    # 4.1+ adds a precision timestamp (8 bytes) before params; for 4.0 the SDK copies disagree,
    # so there the remaining length decides. params (int16) and end-of-data (int32) close it.
    if v41 or (version[0] == 4 and r.end - r.pos in (10, 14)):
        r.take(8)
    (params,) = struct.unpack_from("<h", p, r.take(2))
    fr.models_changed = bool(params & SUFFIX_MODELS_CHANGED)
    return fr


def _rigid_body_description(r: Reader, version: tuple[int, int]) -> tuple[int, str]:
    name = r.cstr()
    bid, _parent = r.i32(), r.i32()
    r.take(12)                                 # offset from parent
    if version >= (3, 0):
        nm = r.count(16)
        r.take(16 * nm)                        # marker offsets (xyz) and active labels
        if version >= (4, 0):
            for _ in range(nm):
                r.cstr()
    return bid, name


def parse_modeldef(p: bytes, version: tuple[int, int]) -> tuple[dict[int, str], bool]:
    """-> ({streaming id: rigid-body name}, complete). Before 4.1 descriptions carry no size, so
    a type we do not parse ends the walk (complete=False) with what was found so far."""
    r = Reader(p)
    names: dict[int, str] = {}
    for _ in range(r.count(4)):
        dtype = r.i32()
        d = r.sub() if version >= (4, 1) else r
        if dtype == 1:
            bid, name = _rigid_body_description(d, version)
            names[bid] = name
        elif version >= (4, 1):
            continue                           # sized: skipped by sub()
        elif dtype == 0:                       # marker set: name, marker names
            d.cstr()
            for _ in range(d.count(1)):
                d.cstr()
        elif dtype == 2:                       # skeleton: name, id, rigid-body descriptions
            d.cstr()
            d.i32()
            for _ in range(d.count(20)):
                _rigid_body_description(d, version)
        else:
            return names, False
    return names, True
