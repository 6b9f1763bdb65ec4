"""Every serial.vec vector through the Python client codec: requests and replies decode to the
listed fields and re-encode to the same bytes; malformed ones are refused with their reason."""
from __future__ import annotations

import struct

import pytest

from mas_protocol import serial, vectors

ALL = [v for v in vectors.load_named("serial.vec") if not v.message.startswith("serial.raw.")]
GOOD = [v for v in ALL if v.reject is None]
BAD = [v for v in ALL if v.reject is not None]
_ARG_KEYS = {"D": "args_d", "L": "args_l", "P": "args_p", "W": "args_w", "x": "args_x",
             "s": "args_s"}
_REPLY_KEYS = {"a": "acc", "E": "speeds", "M": "floor", "N": "prox", "O": "ambient",
               "Q": "steps", "u": "mic", "y": "watchdog"}


def decode(vec):
    kind = vec.message
    if kind == "serial.ascii.req":
        return serial.decode_ascii_request(vec.data)
    if kind == "serial.ascii.reply":
        return serial.decode_ascii_reply(vec.data)
    if kind == "serial.bin.req":
        return serial.decode_batch(vec.data)
    if kind == "serial.bin.reply":
        return serial.decode_bin_reply(vec.data, vec.fields.get("cmds", ""))
    if kind == "serial.stream.pkt":
        return serial.decode_packet(vec.data)
    if kind == "serial.stream":
        rx = serial.StreamReceiver()
        packets = rx.feed(vec.data)
        assert not rx.buf and rx.skipped == 0, vec.where
        return packets
    raise AssertionError(f"{vec.where}: unknown message type {kind}")


def fields_of(msg) -> dict:
    if isinstance(msg, serial.StreamPacket):
        return msg.fields()
    if isinstance(msg, list) and msg and isinstance(msg[0], serial.StreamPacket):
        return {"packets": len(msg), "types": ",".join(serial.ST_NAMES[p.type] for p in msg),
                "seqs": [p.seq for p in msg]}
    if isinstance(msg, serial.AsciiRequest):
        f = {"text": msg.text, "cmd": msg.cmd, "term": msg.term, "lead": msg.lead}
        if msg.args:
            f["args"] = msg.args
        return f
    if isinstance(msg, serial.AsciiReply):
        f = {"lines": len(msg.lines), "letter": msg.letter}
        f.update({f"line{k}": ln for k, ln in enumerate(msg.lines, start=1)})
        if msg.values is not None:
            f["values"] = msg.values
        return f
    if isinstance(msg, serial.BinBatch):
        f = {"cmds": ",".join(c.letter for c in msg.commands), "terminated": int(msg.terminated)}
        for c in msg.commands:
            if c.letter in _ARG_KEYS:
                f.setdefault(_ARG_KEYS[c.letter], []).extend(c.args)
        return f
    f = {"cmds": ",".join(g for g, _ in msg)}
    for g, v in msg:
        if g == "A":
            f.update(zip(("acceleration", "orientation", "inclination"), v))
        elif g == "I":
            f.update(mode=v.mode, width=v.width, height=v.height, size=v.size,
                     pixel0=v.pixel(0), pixel1=v.pixel(1))
        else:
            f[_REPLY_KEYS[g]] = list(v)
    return f


def mismatches(vec, msg) -> list[str]:
    got = fields_of(msg)
    bad = []
    for key, want in vec.fields.items():
        if key.startswith("x_"):
            continue
        have = got.get(key)
        if isinstance(want, int) and isinstance(have, list):
            have = have[0] if len(have) == 1 else have
        if isinstance(want, float):
            want = struct.unpack("<f", struct.pack("<f", want))[0]
        if have != want:
            bad.append(f"{key}: want {want!r}, got {have!r}")
    return bad


def test_file_has_every_message_type_and_rejects():
    assert {v.message for v in GOOD} == {"serial.ascii.req", "serial.ascii.reply",
                                         "serial.bin.req", "serial.bin.reply",
                                         "serial.stream.pkt", "serial.stream"}
    assert {v.message for v in BAD} == {v.message for v in GOOD} - {"serial.stream"}


@pytest.mark.parametrize("vec", GOOD, ids=[v.name for v in GOOD])
def test_good_vector_decodes_and_reencodes(vec):
    msg = decode(vec)
    assert mismatches(vec, msg) == [], vec.where
    if vec.message == "serial.bin.reply":
        assert serial.encode_bin_reply(msg) == vec.data
    elif vec.message == "serial.stream":
        assert b"".join(p.encode() for p in msg) == vec.data
    else:
        assert msg.encode() == vec.data, vec.where


@pytest.mark.parametrize("vec", BAD, ids=[v.name for v in BAD])
def test_malformed_vector_is_refused_with_its_reason(vec):
    with pytest.raises(serial.SerialError) as e:
        decode(vec)
    assert e.value.reason == vec.reject, f"{vec.where}: {e.value}"


def test_canonical_ascii_requests_come_out_of_encode_ascii():
    n = 0
    for v in GOOD:
        if v.message != "serial.ascii.req" or v.fields.get("lead"):
            continue
        args = v.fields.get("args", [])
        args = [args] if isinstance(args, int) else args
        if v.fields["text"] == ",".join([v.fields["cmd"], *map(str, args)]):
            term = serial.tokens_to_bytes(v.fields["term"])
            assert serial.encode_ascii(v.fields["cmd"], *args, term=term) == v.data, v.where
            n += 1
    assert n >= 30


def test_altered_vector_fails_the_comparison():
    vec = next(v for v in GOOD if v.name == "bin_chain_r")
    assert mismatches(vec, decode(vec)) == []
    altered = vectors.Vector(vec.name, vec.message, bytes([0x65]) + vec.data[1:], vec.fields)
    assert mismatches(altered, decode(altered)) == [
        "prox: want [100, 0, 900, 50, 4095, 0, 10, 1000], "
        "got [101, 0, 900, 50, 4095, 0, 10, 1000]"]
    req = next(v for v in GOOD if v.name == "bin_chain")
    wrong = vectors.Vector(req.name, req.message, req.data, {**req.fields, "args_d": [100, -99]})
    assert len(mismatches(wrong, decode(wrong))) == 1


def test_stream_receiver_finds_packets_after_corrupted_and_lost_bytes():
    pkts = [v for v in GOOD if v.message == "serial.stream.pkt"]
    stream = b"".join(v.data for v in pkts) * 3
    damaged = bytearray(stream)
    damaged[len(stream) // 3] ^= 0x10                       # a flipped bit
    del damaged[2 * len(stream) // 3: 2 * len(stream) // 3 + 7]   # lost bytes
    rx = serial.StreamReceiver()
    got = []
    for k in range(0, len(damaged), 13):                   # arbitrary splits
        got += rx.feed(bytes(damaged[k:k + 13]))
    assert rx.bad_crc + rx.skipped > 0
    assert len(got) >= 3 * len(pkts) - 3
    assert all(p.encode() in stream for p in got)
    assert serial.crc16_ccitt(b"123456789") == 0x29B1


def test_stream_command_bytes():
    assert serial.stream_command(20, 7) == bytes([0x8D, 20, 7, 0])
    assert serial.stream_command(0, 0) == bytes([0x8D, 0, 0, 0])
    assert serial.stream_command(20, 7, budget=78) == bytes([0x8D, 20, 15, 78, 0])   # paced 7800 B/s
    assert serial.decode_batch(bytes([0x8D, 20, 15, 78, 0])).commands[0].args == (20, 15, 78)
