"""C++ (agent::bus over the Rust zenoh shim) and Python (eclipse-zenoh) exchange real bus
payloads over a real Zenoh session on loopback: each side encodes with its own codec and the
other decodes, in both directions, for pub/sub and for query/reply."""
from __future__ import annotations

import struct
import time

import numpy as np
import zenoh

from mas_protocol import bus
from mas_protocol.zsession import open_session

N = 200


def wait_for(cond, timeout=10.0):
    """Polls cond (evaluated once per round, it may have effects) until truthy or timeout."""
    deadline = time.monotonic() + timeout
    while True:
        if cond():
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)


def f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0]


PEER_EPOCH = 0x1E7E0001   # the C++ peer's fixed sender epoch (kInteropEpoch)


def pose(i: int, robot: int) -> bus.Pose:
    """Message i of the C++ peer's "pose" format (tools/zenoh_interop_peer.cpp)."""
    return bus.Pose(robot, i, 1000.0 + i * 0.01, 1.7e9 + i * 0.01, f32(10.0 + i * 0.5),
                    f32(20.0 + i * 0.25), f32(-3.0 + i * 0.01), i % 5 != 0, PEER_EPOCH)


def obs(i: int, robot: int) -> bus.Observation:
    entries = []
    for k in range(i % 4):
        sensor = 1 + k % 3
        entries.append(bus.ObsEntry(sensor, (i + k) % 8 if sensor == 1 else 0,
                                    f32(5.0 + i + k * 0.5), f32(100.0 - i - k * 0.25)))
    return bus.Observation(robot, i, 1.7e9 + i * 0.1, entries, PEER_EPOCH)


def pattern(i: int) -> bytes:
    return bytes((i * 31 + k * 7) & 0xFF for k in range(1 + (i * 37) % 700))


def test_cpp_publishes_python_decodes_every_payload(cpp_peer, endpoint):
    with open_session(mode="peer", listen=[endpoint]) as s:
        got = {"pose": [], "obs": [], "pattern": []}
        subs = [s.declare_subscriber(f"mas/{fmt}/7", lambda smp, fmt=fmt: got[fmt].append(
            (str(smp.key_expr), smp.payload.to_bytes()))) for fmt in got]
        for fmt in got:
            p = cpp_peer("--connect", endpoint, "pub", f"mas/{fmt}/7", str(N), fmt, "7")
            p.expect(f"sent {N}", timeout=20)
            assert p.finish() == 0
        assert wait_for(lambda: all(len(v) == N for v in got.values())), {k: len(v) for k, v in got.items()}
        for i in range(N):
            assert got["pose"][i] == ("mas/pose/7", pose(i, 7).encode())  # identical bytes, in order
            assert bus.decode(got["pose"][i][1], "pose") == pose(i, 7)
            assert got["obs"][i][1] == obs(i, 7).encode()
            assert bus.decode(got["obs"][i][1], "obs") == obs(i, 7)
            assert got["pattern"][i][1] == pattern(i)
        del subs


def test_python_publishes_cpp_decodes_and_rejects_malformed(cpp_peer, endpoint, tmp_path):
    # The C++ side listens here, configured by an ordinary Zenoh JSON5 file.
    config = tmp_path / "agent.json5"
    config.write_text('{ mode: "peer", listen: { endpoints: ["%s"] }, '
                      'scouting: { multicast: { enabled: false } } }' % endpoint)
    p = cpp_peer("--config", str(config), "sub", "mas/pose/*", str(N + 1), "15000")
    p.expect("ready")
    with open_session(mode="client", connect=[endpoint]) as s:
        pub = s.declare_publisher("mas/pose/4", congestion_control=zenoh.CongestionControl.BLOCK,
                                  reliability=zenoh.Reliability.RELIABLE)
        assert wait_for(lambda: pub.matching_status.matching)
        sent = [pose(i, 4).encode() for i in range(N)]
        for b in sent:
            pub.put(b)
        pub.put(sent[0][:39])  # truncated: the C++ codec must reject it, not crash
        lines = [p.line(15) for _ in range(N + 1)]
    assert p.finish() == 0
    for i, line in enumerate(lines[:N]):
        tag, key, hexed, verdict, kind, *fields = line.split(" ")
        assert (tag, key, verdict, kind) == ("sample", "mas/pose/4", "ok", "P"), line
        assert bytes.fromhex(hexed) == sent[i]
        m = pose(i, 4)
        assert [int(fields[0]), int(fields[1])] == [m.robot_id, m.seq]
        assert [float(v) for v in fields[2:4]] == [m.source_time, m.stamp]  # %.17g: exact f64
        assert [f32(float(v)) for v in fields[4:7]] == [m.x, m.z, m.heading]  # %.9g: exact f32
        assert int(fields[7]) == int(m.tracking_valid)
    assert lines[N].endswith("reject bad_size"), lines[N]


def test_python_queries_cpp_queryable_for_the_map(cpp_peer, endpoint):
    with open_session(mode="peer", listen=[endpoint]) as s:
        p = cpp_peer("--connect", endpoint, "serve", "mas/map/current", "2")
        p.expect("ready")
        request = bus.MapRequest(robot_id=2, planes=bus.PLANE_VISITS).encode()
        replies = []
        assert wait_for(lambda: replies.extend(s.get("mas/map/current", payload=request, timeout=1.0)) or replies)
        assert p.expect("query mas/map/current").split(" ")[2] == request.hex()
        assert len(replies) == 1 and replies[0].ok is not None
        m = bus.decode(replies[0].ok.payload.to_bytes(), "map")
        i, j = np.indices((12, 24))
        assert (m.seq, m.rows, m.cols, m.cell_size, m.coverage_count, m.step) == (0, 12, 24, 10.0, 3, 40)
        assert np.array_equal(m.occupancy, ((i * 13 + j * 7) % 255).astype(np.uint8))
        assert m.visits is not None and np.all(m.visits == 2)
        bad = list(s.get("mas/map/current", payload=b"Q\x02", timeout=2.0))
        assert len(bad) == 1 and bad[0].err is not None
        assert bad[0].err.payload.to_bytes() == b"bad_size"
    assert p.finish() == 0


def test_cpp_queries_python_queryables(cpp_peer, endpoint):
    occupancy = bus.quantise(np.linspace(0.0, 1.0, 6 * 10).reshape(6, 10))
    served = bus.MapMsg(5, 1.7e9, 6, 10, 2.0, -5.0, 0.0, 4, 0.5, 77, occupancy)
    with open_session(mode="peer", listen=[endpoint]) as s:
        queries = []

        def serve_map(q):
            queries.append(q.payload.to_bytes() if q.payload is not None else b"")
            q.reply("mas/map/current", served.encode())

        qm = s.declare_queryable("mas/map/current", serve_map)
        qe = s.declare_queryable("mas/event/last", lambda q: q.reply_err(b"no event yet"))
        request = bus.MapRequest(robot_id=9, planes=0).encode()
        p = cpp_peer("--connect", endpoint, "get", "mas/map/current", request.hex(), "3000")
        tag, key, hexed, verdict, kind, *fields = p.line().split(" ")
        assert (tag, key, verdict, kind) == ("reply", "mas/map/current", "ok", "M")
        assert bytes.fromhex(hexed) == served.encode()
        assert fields == ["5", "6", "10", "2", "4", "0.5", "1", str(int(occupancy.sum())), "-1"]
        assert p.expect("replies").split(" ")[1] == "1"
        assert queries == [request]
        e = cpp_peer("--connect", endpoint, "get", "mas/event/last", "-", "3000")
        assert e.line() == "error_reply - " + b"no event yet".hex() + " no event yet"
        assert e.expect("replies") == "replies 1"
        del qm, qe
