"""Edge cases of the Python bus codec beyond the vectors: encode-side validation, quantising,
foreign zlib streams, `expect` spellings, key helpers, and random garbage."""
from __future__ import annotations

import random
import zlib

import numpy as np
import pytest

from mas_protocol import bus


def small_map(**kw):
    args = dict(seq=1, stamp=2.0, rows=3, cols=4, cell_size=1.0, origin_x=0.0, origin_z=0.0,
                coverage_count=1, explored_fraction=0.5, step=3,
                occupancy=np.full((3, 4), 127, np.uint8), visits=None)
    args.update(kw)
    return bus.MapMsg(**args)


@pytest.mark.parametrize("msg", [
    bus.Pose(bus.NO_ROBOT, 0, 0.0, 0.0, 0.0, 0.0, 0.0, True),
    bus.Pose(1, 0, 0.0, float("nan"), 0.0, 0.0, 0.0, True),
    bus.Pose(1, -1, 0.0, 0.0, 0.0, 0.0, 0.0, True),
    bus.Pose(1, 0, 0.0, 0.0, 1e39, 0.0, 0.0, True),  # finite, but beyond float32
    bus.Event(1, 0, 0.0, 0.0, 0.0, bus.EVENT_ABORT, "é" * 128),
    bus.Event(1, 0, 0.0, 0.0, 0.0, 9, ""),
    bus.Observation(1, 0, 0.0, [bus.ObsEntry(bus.SENSOR_PROX, 0, 0.0, 0.0)] * 257),
    bus.Observation(1, 0, 0.0, [bus.ObsEntry(bus.SENSOR_CAMERA, 3, 0.0, 0.0)]),
    bus.Telemetry(1, 0, 0.0, 0, 0, 0, 0, 40000, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.0),
    bus.Heartbeat(1, 0, 0.0, 0, 0, 0),
    bus.TrackingStatus(1, 0, 0.0, float("inf"), 0.0, 0, 0),
    bus.TrackingStatus(1, 0, 0.0, 4e38, 0.0, 0, 0),
    bus.MapRequest(planes=8),
    small_map(occupancy=np.full((3, 4), 255, np.uint8)),
    small_map(occupancy=np.full((4, 3), 127, np.uint8)),
    small_map(occupancy=np.full((3, 4), 127, np.int32)),
    small_map(visits=np.zeros((3, 3), np.uint8)),
    small_map(explored_fraction=1.01),
    small_map(encoding=2),
])
def test_encoder_refuses_what_decoders_would_reject(msg):
    with pytest.raises(bus.EncodeError):
        msg.encode()


def test_encode_pose_is_pose_encode():
    """The bridge's fast path writes the same bytes as the dataclass, and refuses the same."""
    for args in [(0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, False),
                 (5, 0xFFFFFFFF, 1e9, -3.5, 120.25, 0.125, -3.0, True)]:
        assert bus.encode_pose(*args) == bus.Pose(*args).encode()
        assert bus.decode(bus.encode_pose(*args), "P") == bus.Pose(*args)
    for bad in [(bus.NO_ROBOT, 0, 0.0, 0.0, 0.0, 0.0, 0.0, True),
                (1, 1 << 32, 0.0, 0.0, 0.0, 0.0, 0.0, True),
                (1, 0, 0.0, float("inf"), 0.0, 0.0, 0.0, True),
                (1, 0, 0.0, 0.0, 0.0, -1e39, 0.0, True)]:
        with pytest.raises(bus.EncodeError):
            bus.encode_pose(*bad)


def test_quantise_rounds_half_away_and_clips():
    p = np.array([0.0, 0.5, 1.0, 0.5 / 254, 1.49 / 254, -0.2, 1.7])
    assert bus.quantise(p).tolist() == [0, 127, 254, 1, 1, 0, 254]
    q = np.arange(255, dtype=np.uint8)
    assert np.array_equal(bus.quantise(bus.dequantise(q)), q)
    assert bus.dequantise(q).dtype == np.float32
    with pytest.raises(ValueError):
        bus.quantise(np.array([0.1, np.nan]))


def test_map_decodes_any_valid_zlib_stream_not_only_level_1():
    m = small_map(visits=np.arange(12, dtype=np.uint8).reshape(3, 4))
    ours = m.encode()
    planes = m.occupancy.tobytes() + m.visits.tobytes()
    other = zlib.compress(planes, 9)
    foreign = ours[:48] + len(other).to_bytes(4, "little") + other
    assert bus.decode(foreign, "map") == m
    assert bus.decode(ours, "map") == m


def test_map_round_trip_with_both_encodings_and_random_planes():
    rng = np.random.default_rng(7)
    for enc in (bus.ENCODING_RAW, bus.ENCODING_ZLIB):
        occ = rng.integers(0, 255, (17, 33), dtype=np.uint8)
        vis = rng.integers(0, 256, (17, 33), dtype=np.uint8)
        m = small_map(rows=17, cols=33, occupancy=occ, visits=vis, encoding=enc)
        back = bus.decode(m.encode())
        assert back == m and back.planes == 3
        assert back.occupancy.flags.writeable


@pytest.mark.parametrize("expect", ["pose", "bus.pose", "P", bus.Pose])
def test_expect_accepts_name_kind_letter_or_class(expect):
    b = bus.Pose(1, 2, 3.0, 4.0, 5.0, 6.0, 0.5, False).encode()
    assert bus.decode(b, expect).seq == 2
    with pytest.raises(bus.DecodeError) as e:
        bus.decode(bus.Heartbeat(1, 0, 0.0, 1, 1, 0).encode(), expect)
    assert e.value.reason == "bad_kind"


def test_unknown_expect_is_a_programming_error():
    with pytest.raises(ValueError, match="unknown expected payload"):
        bus.decode(b"P\x02\x00\x00\x00\x00\x00\x00", "posture")


def test_key_helpers():
    assert bus.key_pose("mas", 3) == "mas/pose/3"
    assert bus.key_pose("lab/run7/", "*") == "lab/run7/pose/*"
    assert bus.key_map("mas") == "mas/map"
    assert bus.key_map_current("mas") == "mas/map/current"
    assert bus.key_obs("mas", 2) == "mas/obs/2"
    assert bus.key_telemetry("mas", 2) == "mas/telemetry/2"
    assert bus.key_heartbeat("mas", "agent", 4) == "mas/heartbeat/agent/4"
    assert bus.key_heartbeat("mas", "server", 0) == "mas/heartbeat/server/0"
    assert bus.key_event("mas") == "mas/event"
    assert bus.key_event_last("mas") == "mas/event/last"
    assert bus.key_event_agent("mas", 3) == "mas/event/agent/3"
    assert bus.key_event_agent("mas/", "*") == "mas/event/agent/*"
    assert bus.key_tracking("mas", 5) == "mas/tracking/5"
    with pytest.raises(ValueError):
        bus.key_heartbeat("mas", "robot", 1)
    with pytest.raises(ValueError):
        bus.key_map("")


def test_agent_event_key_must_name_the_events_robot():
    esc = bus.Event(3, 0, 1.0, 1.0, 0.2, bus.EVENT_ESCAPE, "stuck")
    assert bus.agent_event_error("mas", "mas/event/agent/3", esc) is None
    cam = bus.Event(3, 0, 1.0, 1.0, 0.2, bus.EVENT_CAMERA_OFF, "camera off: no frames")
    assert bus.agent_event_error("mas", "mas/event/agent/3", cam) is None
    assert "does not match" in bus.agent_event_error("mas", "mas/event/agent/2", esc)
    abort = bus.Event(3, 0, 1.0, 1.0, 0.2, bus.EVENT_ABORT, "forged")
    assert "run event" in bus.agent_event_error("mas", "mas/event/agent/3", abort)
    for key in ("mas/event", "mas/event/agent/x", "mas/event/agent/65535", "other/event/agent/3",
                "mas/event/agent/3/4"):
        assert "not an agent's event key" in bus.agent_event_error("mas", key, esc), key


def test_random_garbage_only_ever_raises_decode_error():
    rng = random.Random(2)
    seeds = [m.encode() for m in (
        bus.Pose(1, 2, 3.0, 4.0, 5.0, 6.0, 0.5, True), small_map(), small_map(encoding=0),
        bus.Observation(1, 2, 3.0, [bus.ObsEntry(1, 2, 3.0, 4.0)]),
        bus.Event(1, 2, 3.0, 4.0, 0.5, 3, "why"), bus.MapRequest(),
        bus.Telemetry(1, 0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.0),
        bus.Heartbeat(1, 0, 0.0, 1, 1, 0), bus.TrackingStatus(1, 0, 0.0, 1.0, 0.0, 0, 0))]
    outcomes = {"ok": 0, "rejected": 0}
    for _ in range(3000):
        b = bytearray(rng.choice(seeds))
        for _ in range(rng.randint(1, 4)):
            op = rng.randrange(3)
            if op == 0 and b:
                b[rng.randrange(len(b))] = rng.randrange(256)
            elif op == 1 and b:
                del b[rng.randrange(len(b)):]
            else:
                b += bytes(rng.randrange(256) for _ in range(rng.randint(1, 13)))
        try:
            bus.decode(bytes(b))
            outcomes["ok"] += 1
        except bus.DecodeError as e:
            assert e.reason in bus.REASONS
            outcomes["rejected"] += 1
    assert outcomes["ok"] > 0 and outcomes["rejected"] > 0
