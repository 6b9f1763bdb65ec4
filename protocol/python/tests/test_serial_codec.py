"""Edge cases of the Python serial codec: image decoding to arrays, wide images, the
step-counter wrap, encode-side errors and reply sizing."""
from __future__ import annotations

import numpy as np
import pytest

from mas_protocol import serial


def test_command_bytes_are_negated_letters():
    assert serial.cmd_byte("A") == 0xBF and serial.cmd_byte("a") == 0x9F
    assert serial.cmd_byte("x") == 0x88 and serial.cmd_letter(0xB7) == "I"


def test_chained_batch_encodes_like_serial_md_example():
    b = serial.encode_batch([("D", 100, -100), "N", "Q"])
    assert b == bytes.fromhex("bc 64 00 9c ff b2 af 00")
    assert serial.encode_batch([("L", 3, 1)], terminate=False) == b"\xb4\x03\x01"
    assert serial.reply_size(b) == 20
    assert serial.reply_size("N,I", image_size=1600) == 16 + 3 + 1600


@pytest.mark.parametrize("cmds", [[("D", 40000, 0)], [("L", 256, 0)], [("N", 1)], ["G"],
                                  [("D", 1)]])
def test_bad_batches_refuse_to_encode(cmds):
    with pytest.raises(ValueError):
        serial.encode_batch(cmds)


def test_ascii_encoding_and_its_limits():
    assert serial.encode_ascii("D", -200, 1500) == b"D,-200,1500\r"
    assert serial.encode_ascii("#W", 500, term=b"\n") == b"#W,500\n"
    with pytest.raises(ValueError):
        serial.encode_ascii("G")
    with pytest.raises(ValueError):
        serial.encode_ascii("D", 1.5, 2)
    with pytest.raises(ValueError):
        serial.encode_ascii("T", 10 ** 70)


def test_rgb565_is_big_endian_and_maps_to_rgb_channels():
    # pixel 0: pure red f8 00, pixel 1: pure green 07 e0, pixel 2: pure blue 00 1f, 3: white
    data = bytes.fromhex("f8 00 07 e0 00 1f ff ff 12 34 00 00")
    (letter, img), = serial.decode_bin_reply(bytes([1, 3, 2]) + data, "I")
    assert letter == "I" and (img.width, img.height, img.size) == (3, 2, 12)
    rgb = img.array()
    assert rgb.shape == (2, 3, 3) and rgb.dtype == np.uint8
    assert rgb[0].tolist() == [[248, 0, 0], [0, 252, 0], [0, 0, 248]]
    assert rgb[1, 0].tolist() == [248, 252, 248]
    # 0x1234 = 00010 010001 10100 -> R 2<<3, G 17<<2, B 20<<3
    assert rgb[1, 1].tolist() == [16, 68, 160]
    assert img.pixel(4) == 0x1234


def test_grey_image_is_row_major():
    data = bytes(range(6))
    (_, img), = serial.decode_bin_reply(bytes([0, 3, 2]) + data, ["I"])
    assert img.array().tolist() == [[0, 1, 2], [3, 4, 5]]


def test_image_wider_than_255_needs_the_camera_params():
    cam = serial.camera_params(serial.decode_ascii_reply(b"i,0,320,2,2,640\r\n"))
    reply = bytes([0, 320 & 0xFF, 2]) + bytes(640)
    with pytest.raises(serial.SerialError):
        serial.decode_bin_reply(reply, "I")
    (_, img), = serial.decode_bin_reply(reply, "I", camera=cam)
    assert img.array().shape == (2, 320)
    with pytest.raises(serial.SerialError) as e:
        serial.decode_bin_reply(bytes([1, 64, 2]) + bytes(640), "I", camera=cam)
    assert e.value.reason == "bad_format"


def test_reply_with_unknown_image_mode_is_refused():
    with pytest.raises(serial.SerialError) as e:
        serial.decode_bin_reply(bytes([2, 1, 1, 0, 0]), "I")
    assert e.value.reason == "bad_format"


def test_step_counters_unwrap_across_the_i16_wrap():
    assert serial.step_delta(32767, -32768) == 1
    assert serial.step_delta(-32768, 32767) == -1
    assert serial.step_delta(100, -100) == -200
    u = serial.StepUnwrapper()
    readings = [32000, 32767, -32536, -31000, 32000]
    totals = [u.update(r) for r in readings]
    assert totals == [32000, 32767, 33000, 34536, 32000]  # forward over the wrap, then back
    u.reset(5)
    assert u.update(7) == 7


def test_ascii_request_parsing_follows_the_firmware():
    r = serial.decode_ascii_request(b"\r\nd, 12 ,x,7\r")
    assert (r.cmd, r.args, r.lead, r.term) == ("D", [12], "crlf", "cr")
    assert serial.decode_ascii_request(b"#e\n").cmd == "#E"
    with pytest.raises(serial.SerialError) as e:
        serial.decode_ascii_request(b"\xb2\x00")
    assert e.value.reason == "bad_command"
    with pytest.raises(serial.SerialError) as e:
        serial.decode_ascii_request(b"\r\n")
    assert e.value.reason == "truncated"


def test_ascii_reply_of_several_lines_and_stray_bytes():
    r = serial.decode_ascii_reply(b"v,Version x\r\nHW version: FFFF\r\n")
    assert r.lines == ["v,Version x", "HW version: FFFF"] and r.values is None
    assert serial.ASCII_REPLY_LINES["V"] == 2
    with pytest.raises(serial.SerialError):
        serial.decode_ascii_reply(b"q,1\r,2\r\n")
