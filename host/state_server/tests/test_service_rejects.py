"""Robust input over a real Zenoh session: malformed, wrong-version, out-of-arena, unknown-robot,
mismatched-key payloads are rejected and counted per reason, a re-sent observation is dropped
and counted apart; the server goes on."""
import json

import numpy as np
from mas_protocol import bus

from zbus import Client, wait_for


def test_bad_payloads_are_counted_per_reason(live_server, endpoint):
    s = live_server(robots={1, 2})
    srv = s.server
    c = Client(endpoint)
    try:
        good = bus.Pose(1, 0, 0.0, 0.0, 50.0, 50.0, 0.0, True).encode()
        c.put("mas/pose/1", b"\x00garbage")                                   # bad_kind
        c.put("mas/pose/1", good[:1] + b"\x03" + good[2:])                    # bad_version
        c.put("mas/pose/1", good[:-1])                                        # bad_size
        c.put("mas/pose/1", good[:28] + np.float32(np.nan).tobytes() + good[32:])  # bad_value
        c.put("mas/pose/2", good)                                             # key mismatch
        c.pose(7, 10.0, 10.0)                                                 # unknown_robot
        c.pose(1, 500.0, 10.0)                                                # out_of_arena
        first = bus.Observation(2, 0, 0.0, [bus.ObsEntry(bus.SENSOR_PROX, 0, x, z) for x, z in
                                            ((10.5, 10.5), (-3.0, 10.0), (10.0, 240.0))]).encode()
        c.put("mas/obs/2", first)                                             # 2 entries out
        c.put("mas/obs/2", first)                                             # resent (below)
        c.put("mas/telemetry/1", b"T\x02\x01\x00")                            # bad_size
        want = {"bad_kind": 1, "bad_version": 1, "bad_size": 2, "bad_value": 2,
                "unknown_robot": 1, "out_of_arena": 3}
        assert wait_for(lambda: srv.rejects.snapshot() == want), srv.rejects.snapshot()
        # The same bytes again are an agent host publishing what no acknowledgement covered
        # yet: dropped (never applied twice) and counted apart, not as a reject.
        assert wait_for(lambda: srv.obs_resends_applied == 1), srv.obs_resends_applied
        # Still serving, and the good entry of the mixed observation was applied.
        c.pose(1, 60.0, 60.0)
        assert wait_for(lambda: srv.engine.grid.p[10, 10] > 0.5)
        m = c.get_map()
        assert m is not None and m.occupancy[10, 10] > 127
        assert abs(srv.engine.grid.p[10, 10] - 0.6) < 1e-9                   # duplicate dropped
    finally:
        c.close()
    s.stop()
    metrics = json.loads((srv.records.dir / "metrics.json").read_text())
    assert metrics["rejects"] == want


def test_bad_map_request_is_counted_and_still_answered(live_server, endpoint):
    srv = live_server().server
    c = Client(endpoint)
    try:
        replies = list(c.s.get("mas/map/current", payload=b"Q\x02", timeout=3))
        assert len(replies) == 1 and bus.decode(replies[0].ok.payload.to_bytes(), "map").rows == 120
        assert srv.rejects.snapshot() == {"bad_size": 1}
    finally:
        c.close()
