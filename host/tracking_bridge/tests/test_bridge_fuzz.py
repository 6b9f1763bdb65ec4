"""Whatever values a mocap system sends, the bridge neither raises nor publishes a payload the
agents would reject: random frames of huge, tiny, non-finite, zero and unmapped samples go
through Bridge.on_poses on a real Zenoh session and every pose on the bus decodes."""
from __future__ import annotations

import math
import random
import struct
import threading

from mas_protocol import bus, zsession
from tb_helpers import wait_for

from tracking_bridge.bridge import Bridge
from tracking_bridge.config import BridgeConfig
from tracking_bridge.sources import RawPose

F32_PI = struct.unpack("<f", struct.pack("<f", math.pi))[0]
SPECIAL = [0.0, -0.0, 1e-300, 1e300, -1e300, 3.5e38, 1e37, math.inf, -math.inf, math.nan]


def _value(rnd: random.Random) -> float:
    return rnd.choice(SPECIAL) if rnd.random() < 0.15 else rnd.uniform(-3, 3)


def _sample(rnd: random.Random, t: float) -> RawPose:
    name = rnd.choice(["A", "B", "stranger"])
    pos = (0.0, 0.0, 0.0) if rnd.random() < 0.05 else tuple(_value(rnd) for _ in range(3))
    quat = rnd.choice([(0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.7071, 0.7071),
                       tuple(_value(rnd) for _ in range(4))])
    source_time = rnd.choice([t, t, math.nan, 1e300])
    return RawPose(name, None, pos, quat, rnd.random() > 0.1, source_time, t)


def test_random_frames_never_raise_and_every_pose_decodes(endpoint):
    got, bad, lock = [], [], threading.Lock()
    rendezvous = zsession.open_rendezvous(endpoint)

    def on_pose(sample):
        try:
            msg = bus.decode(bytes(sample.payload.to_bytes()), expect="pose")
        except bus.DecodeError as e:
            msg = e
        with lock:
            (bad if isinstance(msg, bus.DecodeError) else got).append(msg)

    sub = rendezvous.declare_subscriber("fz/pose/*", on_pose)
    session = zsession.open_client(endpoint)
    cfg = BridgeConfig(sources=["vrpn://A,B@127.0.0.1:1"], bodies={"A": 1, "B": 2}, prefix="fz",
                       frame={"preset": "sim"})
    bridge = Bridge(cfg, session)
    rnd = random.Random(5)
    try:
        for k in range(400):
            bridge.on_poses([_sample(rnd, 10.0 + k / 100) for _ in range(rnd.randint(1, 6))])
        assert bridge.published > 100
        assert wait_for(lambda: len(got) + len(bad) >= bridge.published)
    finally:
        bridge.stop()
        session.close()
        sub.undeclare()
        rendezvous.close()
    assert not bad and len(got) == bridge.published
    assert {p.robot_id for p in got} == {1, 2}
    for p in got:
        assert all(math.isfinite(v) for v in (p.source_time, p.x, p.z, p.heading))
        assert abs(p.heading) <= F32_PI  # wrapped to [-pi, pi), then rounded to f32
    counts = bridge.rejects.snapshot()
    assert {"untracked", "non_finite", "unencodable"} <= set(counts), counts
