"""Intel HEX parsing and the bootloader rows built from it (reset vector, slot row, refusals)."""
import pytest

from mas_cli import hexfile
from hexgen import make_hex, program, record


def test_rows_redirect_reset_vector_and_store_entry_in_slot():
    img = hexfile.parse_hex(make_hex(program(entry_pc=0x100, code_words=40)))
    rows = hexfile.build_rows(img, robot_id=0x1234)
    # Chunk 0 spans byte 0 .. last code byte: rows at PC 0, 0x40, ... through the code's row.
    last_code_byte = 0x100 * 2 + 40 * 4 - 1
    assert [r.pc for r in rows[:-1]] == list(range(0, last_code_byte // 2 + 1, 0x40))[: len(rows) - 1]
    first = rows[0].data
    assert first[:6] == bytes([0x40, 0x7F, 0x04, 0x01, 0x00, 0x00])   # GOTO 0x17F40, phantoms dropped
    slot = rows[-1]
    assert slot.pc == hexfile.SLOT_ROW_PC
    # hex bytes 108.. of the slot row are data bytes 81.. (3 of every 4 kept)
    assert slot.data[81:84] == bytes([0x34, 0x12, 0x00])
    assert slot.data[84:90] == bytes([0x00, 0x01, 0x04, 0x00, 0x00, 0x00])   # GOTO 0x000100
    assert set(slot.data[:81]) == {0xFF}


def test_packets_are_101_bytes_with_zero_sum():
    rows = hexfile.build_rows(hexfile.parse_hex(make_hex(program())))
    for r in rows:
        p = r.packet()
        assert len(p) == 101 and p[3] == 0x60 and sum(p) % 256 == 0
        assert p[0] | (p[1] << 8) | (p[2] << 16) == r.pc


def test_code_bytes_land_in_their_row():
    img = hexfile.parse_hex(make_hex(program(entry_pc=0x100, code_words=3)))
    rows = {r.pc: r for r in hexfile.build_rows(img)}
    row = rows[0x100]
    assert row.data[:9] == bytes([0, 0, 0x12, 1, 7, 0x12, 2, 14, 0x12])
    assert set(row.data[9:]) == {0xFF}


def test_refuses_image_overlapping_bootloader():
    blocks = program()
    blocks[hexfile.BOOTLOADER_PC * 2] = bytes(16)
    with pytest.raises(hexfile.HexError, match="overlaps the bootloader"):
        hexfile.build_rows(hexfile.parse_hex(make_hex(blocks)))


def test_config_words_are_dropped_not_flashed():
    text = make_hex(program()).replace(":00000001FF", "") + record(0, 0x04, b"\x00\xF8") + "\n" \
        + record(0, 0x00, b"\xAA" * 4) + "\n" + record(0, 0x01, b"") + "\n"
    img = hexfile.parse_hex(text)
    assert img.dropped_bytes == 4 and max(img.data) < hexfile.PROGRAM_LIMIT_BYTE


@pytest.mark.parametrize("bad,msg", [
    (":10000000", "length"), ("garbage", "does not start"), (":0000000AF6", "unknown record"),
])
def test_malformed_hex_names_the_line(bad, msg):
    with pytest.raises(hexfile.HexError, match=msg):
        hexfile.parse_hex(make_hex(program()).replace(":00000001FF", bad + "\n:00000001FF"))


def test_bad_checksum_rejected():
    text = make_hex(program())
    line = text.splitlines()[1]
    broken = line[:-2] + ("00" if line[-2:] != "00" else "01")
    with pytest.raises(hexfile.HexError, match="line 2: checksum"):
        hexfile.parse_hex(text.replace(line, broken))


def test_end_packet_default_two_seconds():
    assert hexfile.end_packet() == bytes([0x95, 0x00, 0x00, 0xFF])


def test_refuses_hex_without_reset_vector():
    blocks = program(entry_pc=0x100)
    del blocks[0]                                  # code only: the slot row would hold GOTO 0
    with pytest.raises(hexfile.HexError, match="no reset vector"):
        hexfile.build_rows(hexfile.parse_hex(make_hex(blocks)))


def test_refuses_reset_vector_jumping_to_itself_or_into_the_bootloader():
    for target, msg in ((0, "boot-loop"), (hexfile.SLOT_ROW_PC + 0x10, "bootloader area")):
        blocks = program()
        blocks[0] = bytes([target & 0xFF, (target >> 8) & 0xFF, 0x04, 0, (target >> 16) & 0x7F, 0, 0, 0])
        with pytest.raises(hexfile.HexError, match=msg):
            hexfile.build_rows(hexfile.parse_hex(make_hex(blocks)))
