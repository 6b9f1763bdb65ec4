"""The run's MCAP file read back with the mcap library: raw bus channels by key, Foxglove
schema channels for the map grid and the poses, decodable messages."""
import base64
import json

import numpy as np
from mcap.reader import make_reader
from mas_protocol import bus

from zbus import Client, wait_for


def test_mcap_has_bus_and_foxglove_channels(live_server, endpoint):
    s = live_server(robots={1})
    srv = s.server
    c = Client(endpoint)
    try:
        c.pose(1, 40.5, 80.5, heading=0.5)
        c.obs(1, (40.5, 90.5))
        c.telemetry(1, 100.0, 97.0)
        assert wait_for(lambda: srv.engine.step_count >= 12 and 1 in srv.telemetry)
    finally:
        c.close()
    s.stop()
    path = srv.mcap.path
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        channels = {ch.topic: ch for ch in summary.channels.values()}
        schemas = {sc.id: sc for sc in summary.schemas.values()}
        msgs = {}
        for schema, channel, message in r.iter_messages():
            msgs.setdefault(channel.topic, []).append((schema, message))
    for key in ("mas/pose/1", "mas/obs/1", "mas/telemetry/1", "mas/map", "mas/event"):
        assert key in channels and channels[key].schema_id == 0
    assert bus.decode(msgs["mas/obs/1"][0][1].data, "obs").entries[0].z == 90.5
    assert bus.decode(msgs["mas/event"][0][1].data, "event").event == bus.EVENT_START
    want = {"/map/occupancy": "foxglove.Grid", "/robots/1/pose": "foxglove.PoseInFrame",
            "/tf": "foxglove.FrameTransform"}
    for topic, name in want.items():
        ch = channels[topic]
        assert ch.message_encoding == "json" and schemas[ch.schema_id].name == name
        assert schemas[ch.schema_id].encoding == "jsonschema"
    grid = json.loads(msgs["/map/occupancy"][-1][1].data)
    data = np.frombuffer(base64.b64decode(grid["data"]), np.uint8).reshape(240, 120)
    assert grid["column_count"] == 120 and data[90, 40] > 127   # transposed: row = z, col = x
    pose = json.loads(msgs["/robots/1/pose"][0][1].data)
    assert pose["pose"]["position"]["x"] == 0.405 and np.isclose(pose["pose"]["orientation"]["z"], np.sin(0.25))
