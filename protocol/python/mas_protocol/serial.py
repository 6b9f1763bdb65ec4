"""Client-side codec of the e-puck serial protocol (protocol/serial.md): ASCII commands and
replies, binary batches and their concatenated replies, -'I' images, step-counter unwrapping."""
from __future__ import annotations

import re
import struct
from dataclasses import dataclass, field

import numpy as np

from .errors import RejectedInput

BANNER = (b"\x0c\x07WELCOME to the SerCom protocol on e-Puck\r\n"
          b"the EPFL education robot type \"H\" for help\r\n")
# Ends any binary batch (even inside a 4-byte argument) and any ASCII line (serial.md §7).
RESYNC = b"\x00" * 5 + b"\r"
# Our hosts append -'s' rate 0 (stop streaming, serial.md sections 7 and 9): a robot whose
# previous host died, or that took garbage for a start command, may still stream.
STREAM_STOP = b"\x8d\x00\x00\x00"
RESYNC_STOP = RESYNC + STREAM_STOP
MAX_LINE = 63
REASONS = ("bad_command", "truncated", "too_long", "no_terminator", "bad_size", "bad_format",
           "bad_header", "bad_crc")

ASCII_COMMANDS = frozenset("ABCDEFHIJKLMNOPQRSTUV") | {"#W", "#E"}
# Reply letter -> number of integers on the line (serial.md §3).
ASCII_NUMERIC = {"a": 3, "c": 1, "e": 2, "i": 5, "m": 3, "n": 8, "o": 8, "q": 2, "u": 3,
                 "#w": 2, "#e": 4}
# Lines of the reply per ASCII command (every other implemented command answers one line).
ASCII_REPLY_LINES = {"H": 23, "K": 2, "V": 2}

# Binary setters: letter -> struct format of the argument bytes (little-endian).
BIN_SETTERS = {"D": "<hh", "L": "<BB", "P": "<hh", "W": "<BBB", "x": "<H", "s": "<BB"}
# Binary getters: letter -> reply bytes ("I" is 3 + image size).
BIN_GETTERS = {"a": 6, "A": 12, "E": 4, "I": None, "M": 6, "N": 16, "O": 16, "Q": 4, "u": 6,
               "y": 6}
_GETTER_FMT = {"a": "<hhh", "A": "<fff", "E": "<hh", "M": "<hhh", "N": "<8h", "O": "<8h",
               "Q": "<hh", "u": "<hhh", "y": "<HI"}
GREY, RGB565 = 0, 1


class SerialError(RejectedInput):
    """Bytes the codec refuses: `reason` is one of REASONS, `detail` says what was wrong."""


def cmd_byte(letter: str) -> int:
    """The binary command byte -'X' = 256 - ord(X)."""
    return (256 - ord(letter)) & 0xFF


def cmd_letter(byte: int) -> str:
    return chr((256 - byte) & 0xFF)


# ------------------------------------------------------------------ ASCII requests
def encode_ascii(cmd: str, *args: int, term: bytes = b"\r") -> bytes:
    """`encode_ascii("D", 100, -100)` -> b"D,100,-100\\r". Raises ValueError for a command we
    do not implement, a non-integer argument or a line over 63 bytes."""
    if cmd.upper() not in ASCII_COMMANDS:
        raise ValueError(f"unknown ASCII command {cmd!r}")
    if not all(isinstance(a, (int, np.integer)) and not isinstance(a, bool) for a in args):
        raise ValueError(f"ASCII arguments must be integers: {args!r}")
    text = ",".join([cmd, *(str(int(a)) for a in args)])
    if len(text) > MAX_LINE:
        raise ValueError(f"ASCII line of {len(text)} bytes, at most {MAX_LINE}")
    return text.encode("ascii") + term


_TERM_TOKENS = {0x0D: "cr", 0x0A: "lf", 0x00: "nul"}
_TOKEN_BYTES = {"cr": b"\r", "lf": b"\n", "nul": b"\x00"}
_FIELD_RE = re.compile(rb" *([+-]?[0-9]+) *\Z")


def tokens_to_bytes(tokens: str) -> bytes:
    """"crlf" -> b"\\r\\n" (the term / lead spelling of serial.vec)."""
    out, rest = b"", tokens
    while rest:
        for name, b in _TOKEN_BYTES.items():
            if rest.startswith(name):
                out, rest = out + b, rest[len(name):]
                break
        else:
            raise ValueError(f"bad terminator tokens {tokens!r}")
    return out


def _tokens(data: bytes) -> str:
    return "".join(_TERM_TOKENS[b] for b in data)


@dataclass
class AsciiRequest:
    """One ASCII request: `text` the line content as sent, `cmd` the command it selects
    ("D", "#W"), `args` the well-formed integer fields (saturated to i16), `term` and `lead`
    the CR/LF/NUL bytes after and before it as serial.vec tokens ("crlf")."""
    text: str
    cmd: str
    args: list = field(default_factory=list)
    term: str = "cr"
    lead: str = ""

    def encode(self) -> bytes:
        return tokens_to_bytes(self.lead) + self.text.encode("latin-1") + tokens_to_bytes(self.term)


def _parse_args(rest: bytes) -> list[int]:
    """Fields after the command: each must be spaces, sign, digits, spaces; the first bad
    field ends the list (the firmware gives it and the rest their defaults)."""
    if not rest.startswith(b","):
        return []
    out = []
    for f in rest[1:].split(b","):
        m = _FIELD_RE.match(f)
        if not m:
            break
        out.append(max(-32768, min(32767, int(m.group(1)))))
    return out


def decode_ascii_request(data: bytes) -> AsciiRequest:
    """Parse one ASCII request as the firmware reads it (serial.md §3)."""
    i = 0
    while i < len(data) and data[i] in (0x0D, 0x0A, 0x00):
        i += 1
    lead = data[:i]
    if i == len(data):
        raise SerialError("truncated", "no request bytes")
    if data[i] >= 0x80:
        raise SerialError("bad_command", f"byte {data[i]:#04x} starts a binary batch")
    end = i
    while end < len(data) and data[end] not in (0x0D, 0x0A):
        end += 1
    if end == len(data):
        raise SerialError("no_terminator", "line does not end in CR or LF")
    line = data[i:end]
    if len(line) > MAX_LINE:
        raise SerialError("too_long", f"line of {len(line)} bytes, at most {MAX_LINE}")
    term = data[end:]
    if any(b not in _TERM_TOKENS for b in term):
        raise SerialError("bad_format", "bytes after the line terminator")
    content = line.split(b"\x00", 1)[0]
    text = line.decode("latin-1")
    if not content:
        raise SerialError("bad_command", "empty line")
    n = 2 if content[:1] == b"#" else 1
    cmd = content[:n].decode("latin-1").upper()
    if cmd not in ASCII_COMMANDS:
        raise SerialError("bad_command", f"unknown command {cmd!r}")
    return AsciiRequest(text, cmd, _parse_args(content[n:]), _tokens(term), _tokens(lead))


# ------------------------------------------------------------------ ASCII replies
@dataclass
class AsciiReply:
    """One reply: its lines (without CR LF); `letter` is line 1 up to its first comma;
    `values` the integers of a numeric reply (ASCII_NUMERIC), else None."""
    lines: list
    letter: str = ""
    values: list | None = None

    def encode(self) -> bytes:
        return b"".join(line.encode("latin-1") + b"\r\n" for line in self.lines)


def decode_ascii_reply(data: bytes) -> AsciiReply:
    """Parse the complete reply to one ASCII request: one or more lines, each ending CR LF."""
    if not data.endswith(b"\r\n"):
        raise SerialError("bad_format", "reply does not end in CR LF")
    lines = data[:-2].split(b"\r\n")
    for ln in lines:
        if b"\r" in ln or b"\n" in ln:
            raise SerialError("bad_format", "stray CR or LF inside a reply line")
    text = [ln.decode("latin-1") for ln in lines]
    letter = text[0].split(",", 1)[0]
    values = None
    if letter in ASCII_NUMERIC:
        want = ASCII_NUMERIC[letter]
        parts = text[0].split(",")[1:]
        if len(parts) != want or not all(re.fullmatch(r"-?[0-9]+", p) for p in parts):
            raise SerialError("bad_format", f"{letter!r} reply wants {want} integers: {text[0]!r}")
        values = [int(p) for p in parts]
    return AsciiReply(text, letter, values)


@dataclass
class CameraParams:
    """The `I` reply: mode GREY/RGB565, width, height px, zoom, size bytes."""
    mode: int
    width: int
    height: int
    zoom: int
    size: int


def camera_params(reply: AsciiReply) -> CameraParams:
    if reply.letter != "i":
        raise SerialError("bad_format", f"not an 'i' reply: {reply.lines[0]!r}")
    return CameraParams(*reply.values)


# ------------------------------------------------------------------ binary requests
@dataclass
class BinCommand:
    """One command of a batch: letter ("D", "N", "x") and its integer arguments."""
    letter: str
    args: tuple = ()


@dataclass
class BinBatch:
    commands: list
    terminated: bool = True

    @property
    def getters(self) -> list[str]:
        return [c.letter for c in self.commands if c.letter in BIN_GETTERS]

    def encode(self) -> bytes:
        return encode_batch(self.commands, self.terminated)


def _command(c) -> BinCommand:
    if isinstance(c, BinCommand):
        return c
    if isinstance(c, str):
        return BinCommand(c)
    return BinCommand(c[0], tuple(c[1:]))


def encode_batch(commands, terminate: bool = True) -> bytes:
    """`encode_batch([("D", 100, -100), "N", "Q"])` -> bc 64 00 9c ff b2 af 00. Commands are
    BinCommand, letters, or (letter, *args) tuples. Raises ValueError on bad commands."""
    out = bytearray()
    for c in map(_command, commands):
        if c.letter in BIN_SETTERS:
            fmt = BIN_SETTERS[c.letter]
            if c.letter == "s" and len(c.args) == 3:
                fmt = "<BBB"
            try:
                out += bytes([cmd_byte(c.letter)]) + struct.pack(fmt, *c.args)
            except struct.error as e:
                raise ValueError(f"bad arguments {c.args!r} for -'{c.letter}': {e}") from None
        elif c.letter in BIN_GETTERS:
            if c.args:
                raise ValueError(f"-'{c.letter}' takes no arguments")
            out.append(cmd_byte(c.letter))
        else:
            raise ValueError(f"unknown binary command {c.letter!r}")
    if terminate:
        out.append(0)
    return bytes(out)


def decode_batch(data: bytes) -> BinBatch:
    """Parse one binary batch (strictly: unknown or positive bytes in command position are
    bad_command, which the firmware would skip)."""
    cmds, i = [], 0
    while i < len(data):
        b = data[i]
        if b == 0:
            if i + 1 != len(data):
                raise SerialError("bad_format", "bytes after the 0x00 terminator")
            return BinBatch(cmds, True)
        letter = cmd_letter(b)
        if b < 0x80 or (letter not in BIN_SETTERS and letter not in BIN_GETTERS):
            raise SerialError("bad_command", f"byte {b:#04x} at {i} is not a command we know")
        i += 1
        if letter in BIN_SETTERS:
            fmt = BIN_SETTERS[letter]
            if letter == "s" and i + 1 < len(data) and data[i + 1] & ST_PACE:
                fmt = "<BBB"                    # a byte budget follows (serial.md §9)
            n = struct.calcsize(fmt)
            if i + n > len(data):
                raise SerialError("truncated", f"-'{letter}' needs {n} argument bytes")
            cmds.append(BinCommand(letter, struct.unpack_from(fmt, data, i)))
            i += n
        else:
            cmds.append(BinCommand(letter))
    return BinBatch(cmds, False)


# ------------------------------------------------------------------ binary replies
@dataclass
class Image:
    """An -'I' reply: mode GREY/RGB565, width x height px, data row-major (RGB565 big-endian)."""
    mode: int
    width: int
    height: int
    data: bytes

    @property
    def size(self) -> int:
        return len(self.data)

    def pixel(self, k: int) -> int:
        """Raw value of pixel k: u8 grey, or the big-endian u16 RGB565 word."""
        if self.mode == GREY:
            return self.data[k]
        return (self.data[2 * k] << 8) | self.data[2 * k + 1]

    def array(self) -> np.ndarray:
        """Grey: HxW uint8. RGB565: HxWx3 uint8 RGB, each channel's bits in the high bits
        (R = b0 & 0xF8, G = (b0 & 7) << 5 | (b1 & 0xE0) >> 3, B = (b1 & 0x1F) << 3)."""
        raw = np.frombuffer(self.data, np.uint8)
        if self.mode == GREY:
            return raw.reshape(self.height, self.width).copy()
        b0 = raw[0::2].reshape(self.height, self.width)
        b1 = raw[1::2].reshape(self.height, self.width)
        rgb = np.empty((self.height, self.width, 3), np.uint8)
        rgb[..., 0] = b0 & 0xF8
        rgb[..., 1] = ((b0 & 0x07) << 5) | ((b1 & 0xE0) >> 3)
        rgb[..., 2] = (b1 & 0x1F) << 3
        return rgb

    def encode(self) -> bytes:
        return bytes([self.mode, self.width & 0xFF, self.height & 0xFF]) + self.data


def image_bytes(mode: int, width: int, height: int) -> int:
    if mode not in (GREY, RGB565):
        raise SerialError("bad_format", f"image mode {mode}")
    return width * height * (2 if mode == RGB565 else 1)


def _getters(request) -> list[str]:
    if isinstance(request, (bytes, bytearray)):
        return decode_batch(bytes(request)).getters
    if isinstance(request, BinBatch):
        return request.getters
    if isinstance(request, str):
        request = [s for s in request.split(",") if s]
    letters = [_command(c).letter for c in request]
    return [g for g in letters if g in BIN_GETTERS]


def decode_bin_reply(data: bytes, request, camera: CameraParams | None = None) -> list:
    """Split the one reply of a batch into [(letter, value), ...] for its getters in order.
    `request` is the batch bytes, a BinBatch, or getter letters ("N,Q" or ["N", "Q"]).
    Values: tuples of ints (a E M N O Q u), a tuple of 3 floats (A), (timeout_ms, trips) (y),
    an Image (I). `camera` (from the `I` ASCII reply) sizes images wider than 255 px, whose
    header holds only width & 0xff."""
    out, i = [], 0
    for g in _getters(request):
        if g == "I":
            if i + 3 > len(data):
                raise SerialError("bad_size", "reply ends inside an image header")
            mode, w, h = data[i], data[i + 1], data[i + 2]
            if camera is not None:
                if (camera.mode, camera.width & 0xFF, camera.height & 0xFF) != (mode, w, h):
                    raise SerialError("bad_format", "image header disagrees with the camera")
                w, h = camera.width, camera.height
            n = image_bytes(mode, w, h)
            if i + 3 + n > len(data):
                raise SerialError("bad_size", f"image wants {n} bytes, {len(data) - i - 3} left")
            out.append(("I", Image(mode, w, h, bytes(data[i + 3:i + 3 + n]))))
            i += 3 + n
            continue
        n = BIN_GETTERS[g]
        if i + n > len(data):
            raise SerialError("bad_size", f"-'{g}' wants {n} bytes, {len(data) - i} left")
        out.append((g, struct.unpack_from(_GETTER_FMT[g], data, i)))
        i += n
    if i != len(data):
        raise SerialError("bad_size", f"reply is {len(data)} bytes, the getters take {i}")
    return out


def encode_bin_reply(values: list) -> bytes:
    """Inverse of decode_bin_reply (what the firmware sends)."""
    out = bytearray()
    for letter, v in values:
        out += v.encode() if letter == "I" else struct.pack(_GETTER_FMT[letter], *v)
    return bytes(out)


def reply_size(request, image_size: int = 3200) -> int:
    """Bytes the reply of a batch will have (an image counts 3 + image_size)."""
    return sum(3 + image_size if g == "I" else BIN_GETTERS[g] for g in _getters(request))


# ------------------------------------------------------------------ step counters
def step_delta(previous: int, current: int) -> int:
    """Steps moved between two i16 counter readings, across the ±32768 wrap (valid while a
    wheel moves fewer than 32768 steps between readings: 32 s at full speed)."""
    return ((current - previous + 32768) % 65536) - 32768


class StepUnwrapper:
    """Turns successive i16 step-counter readings into one unbounded count."""

    def __init__(self):
        self._last: int | None = None
        self.total = 0

    def update(self, raw: int) -> int:
        if self._last is not None:
            self.total += step_delta(self._last, raw)
        else:
            self.total = raw
        self._last = raw
        return self.total

    def reset(self, raw: int | None = None) -> None:
        self._last = raw
        self.total = 0 if raw is None else raw


# ------------------------------------------------------------------ streaming (serial.md §9)
ST_SENSORS, ST_IMAGE, ST_INFO, ST_REPLY = 1, 2, 3, 4
ST_NAMES = {ST_SENSORS: "sensors", ST_IMAGE: "image", ST_INFO: "info", ST_REPLY: "reply"}
ST_PROX, ST_STEPS, ST_CAMERA = 1, 2, 4          # -'s' flags
ST_PACE = 8                                     # -'s' flags bit 3: a byte budget follows
ST_BUDGET_UNIT = 100                            # bytes per second (budget 0: the wire)
ST_CHUNK_MAX = 1024
ST_REPLY_MAX = 141


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def stream_command(rate: int, flags: int = ST_PROX | ST_STEPS | ST_CAMERA,
                   budget: int | None = None) -> bytes:
    """-'s' rate flags 00: start (rate 20..100 Hz) or, with rate 0, stop streaming. With a
    budget (100 B/s units, 0 the wire): -'s' rate flags|8 budget 00, the stream paced at it."""
    if budget is None:
        return encode_batch([("s", rate, flags)])
    return encode_batch([("s", rate, flags | ST_PACE, budget)])


def _len_ok(ptype: int, n: int) -> bool:
    if ptype == ST_SENSORS:
        return n in (0, 4, 12, 16)
    if ptype == ST_INFO:
        return n in (11, 12)                    # version 1, or 2 with the byte budget
    if ptype == ST_IMAGE:
        return 2 < n <= 2 + ST_CHUNK_MAX
    if ptype == ST_REPLY:
        return 1 <= n <= ST_REPLY_MAX
    return False


@dataclass
class StreamPacket:
    """One streaming packet: type ST_*, seq u8, payload bytes."""
    type: int
    seq: int
    payload: bytes

    def encode(self) -> bytes:
        head = bytes([0xA0 | self.type, self.seq & 0xFF]) + struct.pack("<H", len(self.payload))
        head += self.payload
        return head + struct.pack("<H", crc16_ccitt(head))

    # type-specific views
    def prox(self) -> list[int]:
        v = self.payload[:12]
        out = []
        for k in range(4):
            out += [v[3 * k] | (v[3 * k + 1] & 0x0F) << 8, (v[3 * k + 1] >> 4) | v[3 * k + 2] << 4]
        return out

    def fields(self) -> dict:
        f = {"type": ST_NAMES[self.type], "seq": self.seq, "len": len(self.payload)}
        p = self.payload
        if self.type == ST_SENSORS:
            if len(p) in (12, 16):
                f["prox"] = self.prox()
            if len(p) in (4, 16):
                f["steps"] = list(struct.unpack("<hh", p[-4:]))
        elif self.type == ST_INFO:
            f.update(zip(("version", "rate", "flags", "mode"), p[:4]))
            f.update(zip(("width", "height", "frame_bytes"), struct.unpack("<HHH", p[4:10])))
            f["orientation"] = p[10]
            if len(p) == 12:
                f["budget"] = p[11]
        elif self.type == ST_IMAGE:
            f.update(offset=struct.unpack("<H", p[:2])[0], data_len=len(p) - 2, byte0=p[2])
        else:
            f["data_len"] = len(p)
            if p.endswith(b"\r\n"):
                f["line1"] = p.split(b"\r\n", 1)[0].decode("latin-1")
        return f


def _check_header(data: bytes) -> tuple[int, int]:
    if len(data) < 4:
        raise SerialError("truncated", "a packet header is 4 bytes")
    ptype, n = data[0] & 0x0F, data[2] | data[3] << 8
    if data[0] & 0xF0 != 0xA0 or ptype not in ST_NAMES:
        raise SerialError("bad_header", f"byte {data[0]:#04x} is not a packet start")
    if not _len_ok(ptype, n):
        raise SerialError("bad_size", f"{ST_NAMES[ptype]} packet of {n} payload bytes")
    return ptype, n


def decode_packet(data: bytes) -> StreamPacket:
    """Exactly one packet (strict: nothing after it)."""
    ptype, n = _check_header(data)
    if len(data) < n + 6:
        raise SerialError("truncated", f"packet wants {n + 6} bytes, has {len(data)}")
    if len(data) > n + 6:
        raise SerialError("bad_size", f"{len(data) - n - 6} bytes after the packet")
    if crc16_ccitt(data[:n + 4]) != (data[n + 4] | data[n + 5] << 8):
        raise SerialError("bad_crc", "checksum mismatch")
    return StreamPacket(ptype, data[1], bytes(data[4:n + 4]))


class StreamReceiver:
    """Finds packets in a byte stream: skips bytes until a plausible header, waits for the
    whole packet, and on a bad checksum drops one byte and hunts again (so a corrupted or lost
    byte costs the packets it touched, not the stream). Counts what it refused."""

    def __init__(self):
        self.buf = bytearray()
        self.bad_crc = 0
        self.skipped = 0

    def feed(self, data: bytes) -> list[StreamPacket]:
        self.buf += data
        out = []
        while len(self.buf) >= 4:
            try:
                _, n = _check_header(bytes(self.buf[:4]))
            except SerialError:
                del self.buf[0]
                self.skipped += 1
                continue
            if len(self.buf) < n + 6:
                break
            try:
                out.append(decode_packet(bytes(self.buf[:n + 6])))
                del self.buf[:n + 6]
            except SerialError:
                self.bad_crc += 1
                del self.buf[0]
                self.skipped += 1
        return out
