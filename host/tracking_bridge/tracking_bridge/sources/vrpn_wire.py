"""VRPN connection-layer wire format (vrpn_Connection 07.xx): cookie, message framing, name
descriptions and the `vrpn_Tracker Pos_Quat` body. All fields big-endian."""
from __future__ import annotations

import struct

from mas_protocol.errors import RejectedInput

MAGIC = b"vrpn: ver. "
MAJOR = b"07."              # peers must match up to the last '.'; the minor may differ
COOKIE_SIZE = 24            # 16-char magic, two spaces, log-mode digit, NUL padding
OUR_VERSION = "07.38"
HEADER = struct.Struct("!iiiiii")   # length, tv_sec, tv_usec, sender, type, sequence (padding)
HEADER_SIZE = 24
MAX_MESSAGE = 64000         # vrpn_CONNECTION_TCP_BUFLEN
POS_QUAT = struct.Struct("!ii3d4d")  # sensor, sensor again (alignment), pos[3] m, quat x,y,z,w
POS_QUAT_NAME = "vrpn_Tracker Pos_Quat"
CONTROL_SENDER = "VRPN Control"
SENDER_DESCRIPTION, TYPE_DESCRIPTION, UDP_DESCRIPTION = -1, -2, -3
MAX_NAME = 100              # vrpn_CNAME_LENGTH


class WireError(RejectedInput):
    """Malformed VRPN input; `reason` is the rejection counter's key."""


def make_cookie(version: str = OUR_VERSION) -> bytes:
    return f"vrpn: ver. {version}  0".encode().ljust(COOKIE_SIZE, b"\0")


def check_cookie(cookie: bytes) -> str:
    """Returns the peer's version text ("07.35"); raises WireError on another major version or
    a malformed cookie. Padding bytes are not checked (old servers sent garbage there)."""
    if len(cookie) < COOKIE_SIZE or not cookie.startswith(MAGIC + MAJOR):
        raise WireError("bad_cookie", repr(bytes(cookie[:COOKIE_SIZE])))
    return cookie[len(MAGIC):len(MAGIC) + 5].decode("ascii", "replace")


def frame(sender: int, mtype: int, payload: bytes, t: float = 0.0, seq: int = 0) -> bytes:
    """Length counts the 24-byte header and the unpadded payload; payload padded to 8."""
    sec = int(t)
    usec = min(int((t - sec) * 1e6), 999_999)
    pad = (-len(payload)) % 8
    return HEADER.pack(HEADER_SIZE + len(payload), sec, usec, sender, mtype, seq) + payload + b"\0" * pad


def scan_messages(buf) -> tuple[list[tuple[int, int, float, int, int]], int]:
    """-> ([(sender, type, time s, payload offset, payload length)], bytes consumed) for the
    complete messages in buf; an incomplete tail is left unconsumed. Payloads are not copied
    (a Pos_Quat body is unpacked in place). A length field outside [24, 64000] raises
    WireError("bad_header") carrying the messages framed before it in `.framed` and their
    end in `.used`: the stream can no longer be framed after that point."""
    out, pos, end = [], 0, len(buf)
    unpack = HEADER.unpack_from
    while end - pos >= HEADER_SIZE:
        length, sec, usec, sender, mtype, _seq = unpack(buf, pos)
        if length < HEADER_SIZE or length > MAX_MESSAGE:
            err = WireError("bad_header", f"length field {length}")
            err.framed, err.used = out, pos
            raise err
        total = HEADER_SIZE + ((length - HEADER_SIZE + 7) & ~7)
        if end - pos < total:
            break
        out.append((sender, mtype, sec + usec * 1e-6, pos + HEADER_SIZE, length - HEADER_SIZE))
        pos += total
    return out, pos


def decode_name(payload: bytes) -> str:
    """Sender/type description: int32 length (with NUL) then the name and its NUL."""
    if len(payload) < 5:
        raise WireError("bad_description", f"{len(payload)} bytes")
    (n,) = struct.unpack_from("!i", payload)
    if n < 1 or n > MAX_NAME + 1 or 4 + n > len(payload):
        raise WireError("bad_description", f"name length {n} in {len(payload)} bytes")
    return payload[4:4 + n].split(b"\0", 1)[0].decode("utf-8", "replace")


def decode_pos_quat(buf, offset: int = 0, length: int | None = None) -> tuple[int, tuple, tuple]:
    """The Pos_Quat body at buf[offset:offset + length] (default: all of buf) -> (sensor,
    (x, y, z) m, (qx, qy, qz, qw)). The second int is alignment padding that stock servers
    fill with the sensor number again; it is not checked."""
    if length is None:
        length = len(buf) - offset
    if length != POS_QUAT.size:
        raise WireError("bad_pos_quat_length", f"{length} bytes, expected 64")
    sensor, _pad, x, y, z, qx, qy, qz, qw = POS_QUAT.unpack_from(buf, offset)
    return sensor, (x, y, z), (qx, qy, qz, qw)
