"""Builds small Intel HEX images for the flashing tests."""
from __future__ import annotations


def record(addr: int, rtype: int, data: bytes) -> str:
    body = bytes([len(data), (addr >> 8) & 0xFF, addr & 0xFF, rtype]) + data
    return ":" + (body + bytes([(-sum(body)) & 0xFF])).hex().upper()


def make_hex(blocks: dict[int, bytes]) -> str:
    """blocks: hex byte address -> bytes. Emits 16-byte data records with 04 records as needed."""
    lines, upper = [], None
    for base, data in sorted(blocks.items()):
        for off in range(0, len(data), 16):
            a = base + off
            if a >> 16 != upper:
                upper = a >> 16
                lines.append(record(0, 0x04, bytes([upper >> 8, upper & 0xFF])))
            lines.append(record(a & 0xFFFF, 0x00, data[off:off + 16]))
    lines.append(record(0, 0x01, b""))
    return "\n".join(lines) + "\n"


def program(entry_pc: int = 0x100, code_words: int = 40) -> dict[int, bytes]:
    """A GOTO entry at the reset vector and `code_words` instructions at entry_pc."""
    goto = bytes([entry_pc & 0xFF, (entry_pc >> 8) & 0xFF, 0x04, 0x00, (entry_pc >> 16) & 0x7F, 0, 0, 0])
    code = bytearray()
    for k in range(code_words):
        code += bytes([k & 0xFF, (k * 7) & 0xFF, 0x12, 0x00])
    return {0: goto, entry_pc * 2: bytes(code)}
