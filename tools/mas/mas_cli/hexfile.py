"""Intel HEX (INHX32) images for the e-puck's dsPIC30F6014A and their bootloader packets.

Facts from the e-puck Tiny bootloader and epuckupload (shared/reference/epuck-protocol.md §3):
hex byte address = 2 x program-counter address, 4 hex bytes per 24-bit instruction (the 4th is
a phantom byte), rows of 32 instructions, the reset vector redirected to the bootloader and the
user's entry point stored in the slot row just below the bootloader.
"""
from __future__ import annotations

from dataclasses import dataclass, field

ROW_INSTRUCTIONS = 32
ROW_HEX_BYTES = ROW_INSTRUCTIONS * 4          # 128 hex bytes per row
ROW_DATA_BYTES = ROW_INSTRUCTIONS * 3         # 96 bytes sent per row
BOOTLOADER_PC = 0x17F40                       # GOTO target of the reset vector
SLOT_ROW_PC = 0x17F00                         # row holding robot id and GOTO user-entry
FLASH_END_PC = 0x18000                        # 48 K instruction words (144 KB)
PROGRAM_LIMIT_BYTE = 0x40000                  # beyond: config words, data EEPROM (not flashed)
CHUNK = 0x10000                               # epuckupload keeps memory per 64 KiB chunk


class HexError(ValueError):
    """A HEX file that cannot or must not be flashed; the message names the line or address."""


@dataclass
class FlashImage:
    """Program memory as hex byte address -> byte, plus what was left out."""
    data: dict[int, int] = field(default_factory=dict)
    dropped_bytes: int = 0          # config / EEPROM bytes the bootloader cannot write

    def used_pcs(self) -> tuple[int, int]:
        addrs = sorted(self.data)
        return addrs[0] // 2, addrs[-1] // 2


def parse_hex(text: str) -> FlashImage:
    """Parse INHX32 text strictly: bad characters, lengths or checksums raise HexError."""
    img = FlashImage()
    upper = 0
    saw_eof = False
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        if saw_eof:
            raise HexError(f"line {lineno}: data after the end-of-file record")
        if not line.startswith(":"):
            raise HexError(f"line {lineno}: does not start with ':'")
        try:
            rec = bytes.fromhex(line[1:])
        except ValueError:
            raise HexError(f"line {lineno}: not hexadecimal") from None
        if len(rec) < 5 or len(rec) != rec[0] + 5:
            raise HexError(f"line {lineno}: length field {rec[0] if rec else '?'} does not match the record")
        if sum(rec) & 0xFF:
            raise HexError(f"line {lineno}: checksum mismatch")
        count, addr, rtype, payload = rec[0], (rec[1] << 8) | rec[2], rec[3], rec[4:-1]
        if rtype == 0x00:
            base = (upper << 16) + addr
            for k, b in enumerate(payload):
                a = base + k
                if a >= PROGRAM_LIMIT_BYTE:
                    img.dropped_bytes += 1
                else:
                    img.data[a] = b
        elif rtype == 0x01:
            saw_eof = True
        elif rtype == 0x04:
            if count != 2:
                raise HexError(f"line {lineno}: extended linear address record needs 2 bytes")
            upper = (payload[0] << 8) | payload[1]
        elif rtype in (0x02, 0x03, 0x05):
            raise HexError(f"line {lineno}: record type {rtype:02X} is not used by dsPIC images")
        else:
            raise HexError(f"line {lineno}: unknown record type {rtype:02X}")
    if not saw_eof:
        raise HexError("missing end-of-file record")
    if not img.data:
        raise HexError("no program memory in this HEX file")
    return img


def goto_bytes(target_pc: int) -> list[int]:
    """Two instruction words of `GOTO target` in hex byte order (low, high, upper, phantom)."""
    return [target_pc & 0xFF, (target_pc >> 8) & 0xFF, 0x04, 0x00, (target_pc >> 16) & 0x7F, 0, 0, 0]


def check_image(img: FlashImage) -> None:
    """Refuse an image that would overwrite the slot row or the bootloader."""
    bad = [a for a in img.data if a // 2 >= SLOT_ROW_PC]
    if bad:
        lo, hi = min(bad) // 2, max(bad) // 2
        raise HexError(
            f"refusing to flash: the image writes program memory 0x{lo:05X}..0x{hi:05X}, which overlaps "
            f"the bootloader (0x{BOOTLOADER_PC:05X}..0x{FLASH_END_PC - 1:05X}) or its slot row "
            f"(0x{SLOT_ROW_PC:05X}); relink the program below 0x{SLOT_ROW_PC:05X}")


def reset_entry(img: FlashImage) -> int:
    """The program's entry point: the target of the GOTO at the reset vector (PC 0). Refuses an
    image without one: the bootloader's slot row would then hold GOTO 0, which jumps back into
    the bootloader, and the robot would boot-loop."""
    mem = img.data
    if not all(a in mem for a in (0, 1, 2, 4)):
        raise HexError("refusing to flash: the image has no reset vector (a GOTO at program "
                       "address 0); the robot would boot-loop. Link it with the standard startup code")
    if mem[2] != 0x04:
        raise HexError("refusing to flash: the reset vector (address 0) does not hold a GOTO instruction")
    entry = mem[0] | (mem[1] << 8) | ((mem[4] & 0x7F) << 16)
    if entry == 0 or entry >= SLOT_ROW_PC:
        raise HexError(f"refusing to flash: the reset vector jumps to 0x{entry:05X}, "
                       + ("itself (the robot would boot-loop)" if entry == 0 else
                          f"inside the bootloader area (0x{SLOT_ROW_PC:05X}..)"))
    return entry


@dataclass(frozen=True)
class Row:
    pc: int                 # word address of the row's first instruction
    data: bytes             # 96 bytes: 32 x (low, high, upper)

    def packet(self) -> bytes:
        body = bytes([self.pc & 0xFF, (self.pc >> 8) & 0xFF, (self.pc >> 16) & 0xFF, ROW_DATA_BYTES]) + self.data
        return body + bytes([(-sum(body)) & 0xFF])


def _row_from(mem: dict[int, int], base: int) -> bytes:
    out = bytearray()
    for k in range(ROW_HEX_BYTES):
        if k % 4 != 3:
            out.append(mem.get(base + k, 0xFF))
    return bytes(out)


def build_rows(img: FlashImage, robot_id: int = 0) -> list[Row]:
    """The rows epuckupload sends, in its order: every row of each 64 KiB chunk from the chunk
    base to the highest used byte (holes = 0xFF), with the reset vector redirected to the
    bootloader; then the slot row with the robot id and GOTO to the program's own entry."""
    check_image(img)
    mem = dict(img.data)
    entry = reset_entry(img)
    for k, b in enumerate(goto_bytes(BOOTLOADER_PC)):
        mem[k] = b
    rows: list[Row] = []
    for chunk in sorted({a // CHUNK for a in mem}):
        base = chunk * CHUNK
        top = max(a for a in mem if a // CHUNK == chunk)
        for row_base in range(base, top + 1, ROW_HEX_BYTES):
            rows.append(Row(row_base // 2, _row_from(mem, row_base)))
    slot = {SLOT_ROW_PC * 2 + k: 0xFF for k in range(ROW_HEX_BYTES)}
    slot_bytes = [robot_id & 0xFF, (robot_id >> 8) & 0xFF, 0, 0] + goto_bytes(entry)
    for k, b in enumerate(slot_bytes):
        slot[SLOT_ROW_PC * 2 + 108 + k] = b
    rows.append(Row(SLOT_ROW_PC, _row_from(slot, SLOT_ROW_PC * 2)))
    return rows


def end_packet(success_light_s: float = 2.0) -> bytes:
    """[dur_lo dur_hi 00 FF]: LED on for dur x 13.4 ms, then run the program (0 = forever)."""
    dur = int(success_light_s / 13.4e-3 + 0.5) & 0xFFFF
    return bytes([dur & 0xFF, dur >> 8, 0x00, 0xFF])
