"""Emulation of the e-puck's Tiny bootloader (reference section 3.1), byte by byte in sim time:
wait for 0xC1 (else boot the firmware), answer 'q' 'K', take 101-byte row packets
[addr_lo addr_mid addr_hi 0x60] + 96 data bytes + checksum (8-bit sum of all 101 bytes = 0),
reply 'K' (row stored) or 'N' (bad checksum), end on [dur_lo dur_hi 0x00 0xFF] (success light
for dur x 13.4 ms, 0 = forever, then boot). Any byte gap longer than the timeout also boots."""
from __future__ import annotations

from dataclasses import dataclass, field

ROW_PACKET = 101
ROW_DATA = 96            # 32 instructions x 3 bytes (low, high, upper)
LIGHT_UNIT_S = 0.0134    # one unit of the end packet's success-light duration
HANDSHAKE = 0xC1


@dataclass
class FlashLog:
    """What a flashing session wrote. rows: PC word address of the row -> 96 data bytes."""
    rows: dict[int, bytes] = field(default_factory=dict)
    packets_ok: int = 0
    packets_bad: int = 0
    sessions: int = 0
    completed: int = 0      # end packets received

    def to_json(self) -> dict:
        return {"rows": {f"0x{a:06X}": d.hex() for a, d in sorted(self.rows.items())},
                "packets_ok": self.packets_ok, "packets_bad": self.packets_bad,
                "sessions": self.sessions, "completed": self.completed}


class TinyBootloader:
    """State machine. feed() takes one byte at sim time t and returns the reply bytes;
    poll(t) returns True once the firmware should be started."""

    def __init__(self, window: float, byte_timeout: float, log: FlashLog):
        self.window = window
        self.byte_timeout = byte_timeout
        self.log = log
        self.state = "off"
        self.deadline = 0.0
        self.buf = bytearray()
        self.light_on = False

    @property
    def active(self) -> bool:
        return self.state != "off"

    def start(self, t: float) -> None:
        """Reset or power-on: the bootloader listens for `window` s."""
        self.state = "wait"
        self.deadline = t + self.window
        self.buf.clear()
        self.light_on = False

    def poll(self, t: float) -> bool:
        if self.state in ("wait", "packets") and t >= self.deadline:
            self.state = "off"
            return True
        if self.state == "light" and t >= self.deadline:
            self.state = "off"
            self.light_on = False
            return True
        return False

    def feed(self, byte: int, t: float) -> tuple[bytes, bool]:
        """One received byte -> (reply, boot_now)."""
        if self.state == "wait":
            if byte == HANDSHAKE:
                self.state = "packets"
                self.deadline = t + self.byte_timeout
                self.log.sessions += 1
                return b"qK", False
            self.state = "off"
            return b"", True
        if self.state != "packets":
            return b"", False    # success light or off: the byte is ignored
        self.deadline = t + self.byte_timeout
        self.buf.append(byte)
        if len(self.buf) == 4 and self.buf[3] == 0xFF:
            dur = self.buf[0] | self.buf[1] << 8
            self.buf.clear()
            self.log.completed += 1
            self.state = "light"
            self.light_on = True
            self.deadline = float("inf") if dur == 0 else t + dur * LIGHT_UNIT_S
            return b"", False
        if len(self.buf) < ROW_PACKET:
            return b"", False
        pkt = bytes(self.buf)
        self.buf.clear()
        if sum(pkt) & 0xFF:
            self.log.packets_bad += 1
            return b"N", False
        addr = pkt[0] | pkt[1] << 8 | pkt[2] << 16
        self.log.rows[addr] = pkt[4:4 + ROW_DATA]
        self.log.packets_ok += 1
        return b"K", False


def row_packet(addr: int, data: bytes) -> bytes:
    """The host side of one row (what epuckupload sends): for tests and tools."""
    if len(data) != ROW_DATA:
        raise ValueError("a row is 96 bytes")
    body = bytes([addr & 0xFF, addr >> 8 & 0xFF, addr >> 16 & 0xFF, 0x60]) + data
    return body + bytes([(256 - sum(body) % 256) % 256])
