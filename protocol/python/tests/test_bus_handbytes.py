"""Bus vectors checked against bytes worked out by hand from the bus.md tables (so neither
the generator nor the codec is trusted blindly)."""
from __future__ import annotations

import pytest

from mas_protocol import bus, vectors

VEC = {v.name: v for v in vectors.load_named("bus.vec")}

# 1700000000 = 0x6553F100 lies in [2^30, 2^31): f64 exponent 1023 + 30 = 0x41D, mantissa
# (1700000000 - 2^30) << 22 = 0x954FC40000000, one mantissa unit = 2^-22 s.
POSE_BASIC = bytes.fromhex(
    "50 02 03 00"                # 'P', version 2, robot_id 3
    "78 56 34 12"                # epoch 0x12345678
    "07 00 00 00"                # seq 7
    "00 00 00 00 00 02 90 40"    # source_time 1024.5 = 0x4090020000000000
    "00 00 10 40 fc 54 d9 41"    # stamp 1700000000.25: + 0.25 = 2^20 units -> 0x41D954FC40100000
    "00 00 72 42"                # x 60.5 = 2^5 * 1.890625 -> 0x42720000
    "00 80 f0 42"                # z 120.25 = 2^6 * 1.87890625 -> 0x42F08000
    "db 0f c9 3f"                # heading float32(pi/2) = 0x3FC90FDB
    "01 00 00 00")               # flags: tracking_valid; reserved

MAP_RAW_SMALL = bytes.fromhex(
    "4d 02 ff ff"                # 'M', 2, robot_id none
    "01 00 ed 5e"                # epoch 0x5EED0001 (the generator's default)
    "2a 00 00 00"                # seq 42
    "00 00 20 40 fc 54 d9 41"    # stamp 1700000000.5: + 2^21 units
    "02 00 03 00"                # rows 2, cols 3
    "00 00 80 3f"                # cell_size 1.0
    "00 00 70 c2 00 00 f0 c2"    # origin_x -60.0 = 0xC2700000, origin_z -120.0 = 0xC2F00000
    "02 00 00 01"                # coverage_count 2, encoding raw, planes occupancy
    "00 00 00 3f"                # explored_fraction 0.5
    "07 00 00 00 06 00 00 00"    # step 7, data_len 6
    "00 7f fe 7f 01 fd")         # occupancy row-major: (0,0) (0,1) (0,2) (1,0) (1,1) (1,2)

HEARTBEAT_AGENT = bytes.fromhex(
    "48 02 03 00 01 00 ed 5e"    # 'H', 2, robot 3, epoch 0x5EED0001
    "3c 00 00 00"                # seq 60
    "00 00 c0 40 fc 54 d9 41"    # stamp 1700000003.0: + 3 * 2^22 units = 0xC00000
    "01 01 00 00 60 ea 00 00")   # role agent, state running, reserved, uptime 60000 = 0xEA60

EVENT_START = bytes.fromhex(
    "45 02 ff ff 01 00 ed 5e"    # 'E', 2, none, epoch 0x5EED0001
    "00 00 00 00"                # seq 0
    "00 00 00 40 fc 54 d9 41"    # stamp 1700000000.0
    "00 00 00 00 00 00 00 00"    # mission_time 0
    "00 00 00 00 01 00 00 00")   # explored 0, event start, reserved, reason_len 0


@pytest.mark.parametrize("name,data", [("pose_basic", POSE_BASIC),
                                       ("map_raw_small", MAP_RAW_SMALL),
                                       ("heartbeat_agent", HEARTBEAT_AGENT),
                                       ("event_start_empty_reason", EVENT_START)])
def test_vector_matches_hand_computed_bytes(name, data):
    assert VEC[name].data == data


def test_encoder_matches_hand_computed_bytes():
    assert bus.Pose(3, 7, 1024.5, 1700000000.25, 60.5, 120.25, 1.5707963267948966,
                    True, epoch=0x12345678).encode() == POSE_BASIC
    assert bus.Heartbeat(3, 60, 1700000003.0, bus.ROLE_AGENT, bus.STATE_RUNNING,
                         60000, epoch=0x5EED0001).encode() == HEARTBEAT_AGENT
    assert bus.Event(bus.NO_ROBOT, 0, 1700000000.0, 0.0, 0.0, bus.EVENT_START,
                     "", epoch=0x5EED0001).encode() == EVENT_START


def test_decoder_reads_hand_computed_bytes():
    p = bus.decode(POSE_BASIC, "pose")
    assert (p.robot_id, p.epoch, p.seq, p.source_time, p.stamp) == (3, 0x12345678, 7, 1024.5,
                                                                  1700000000.25)
    assert (p.x, p.z, p.tracking_valid) == (60.5, 120.25, True)
    m = bus.decode(MAP_RAW_SMALL, "map")
    assert m.occupancy.tolist() == [[0, 127, 254], [127, 1, 253]]
    assert m.visits is None and m.encoding == bus.ENCODING_RAW
    assert (m.origin_x, m.origin_z, m.explored_fraction) == (-60.0, -120.0, 0.5)
