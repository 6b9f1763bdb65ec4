"""Random bytes into the VRPN and NatNet decoders: they either decode or raise their own
error type with a reason, never anything else (a fuzz pass seeded for repeatability)."""
from __future__ import annotations

import random
import struct

from hil_stub.mocap import NatNetServer

from tracking_bridge.sources import natnet_wire as nw
from tracking_bridge.sources import vrpn_wire as w


def _mutations(seed_bytes: bytes, rnd: random.Random, n: int):
    for _ in range(n):
        b = bytearray(seed_bytes)
        for _ in range(rnd.randint(1, 6)):
            op = rnd.random()
            if op < 0.5 and b:
                b[rnd.randrange(len(b))] = rnd.randrange(256)
            elif op < 0.8:
                del b[rnd.randrange(len(b) + 1):]
            else:
                b += bytes(rnd.randrange(256) for _ in range(rnd.randint(1, 16)))
        yield bytes(b)


def test_vrpn_decoders_only_raise_wire_errors():
    rnd = random.Random(11)
    seed = (w.frame(1, -1, struct.pack("!i", 3) + b"T0\0") +
            w.frame(1, 4, w.POS_QUAT.pack(0, 0, 1, 2, 3, 0, 0, 0, 1)))
    for data in _mutations(seed, rnd, 3000):
        try:
            msgs, used = w.scan_messages(data)
        except w.WireError as e:
            assert e.reason == "bad_header" and 0 <= e.used <= len(data)
            msgs, used = e.framed, e.used
        assert 0 <= used <= len(data)
        for _sender, mtype, _t, off, n in msgs:
            assert off + n <= used
            payload = data[off:off + n]
            for decode in (w.decode_name, w.decode_pos_quat):
                try:
                    decode(payload)
                except w.WireError as e:
                    assert e.reason in ("bad_description", "bad_pos_quat_length")
            try:  # in place, as the client decodes reports
                assert w.decode_pos_quat(data, off, n) == w.decode_pos_quat(payload)
            except w.WireError as e:
                assert e.reason == "bad_pos_quat_length" and n != 64
        try:
            w.check_cookie(data[:24])
        except w.WireError as e:
            assert e.reason == "bad_cookie"


def test_natnet_decoders_only_raise_parse_errors():
    rnd = random.Random(12)
    for version in ((3, 0), (4, 0), (4, 1)):
        srv = NatNetServer(version=version)
        srv.set_bodies([(1, "A"), (2, "Rigid Body 2")])
        frame = srv._frame_payload(3, [(1, (1, 2, 3), (0, 0, 0, 1), True),
                                       (2, (4, 5, 6), (0, 0, 0, 1), True)], False, 0.5)
        model = srv._modeldef_payload()
        for seed, parse in ((frame, nw.parse_frame), (model, nw.parse_modeldef)):
            for data in _mutations(seed, rnd, 1500):
                try:
                    parse(data, version)
                except nw.ParseError as e:
                    assert e.reason in ("truncated", "bad_count")
        for data in _mutations(srv._serverinfo_payload(), rnd, 300):
            try:
                nw.parse_serverinfo(data)
            except nw.ParseError as e:
                assert e.reason == "truncated"
