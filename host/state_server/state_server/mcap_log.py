"""MCAP recording of the bus traffic a run saw: every payload raw on a channel named by its
Zenoh key, plus Foxglove-schema JSON channels (foxglove.Grid for the map, foxglove.PoseInFrame
and foxglove.FrameTransform for poses) so the run opens in Foxglove as a map with robots.

Foxglove frames: "arena" has x = arena x and y = arena z in metres (z up), so the arena
heading phi (from +x toward +z) is a yaw about +z.
"""
from __future__ import annotations

import base64
import json
import math
import threading
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

RAW_ENCODING = "mas-bus-v1"   # protocol/bus.md layout version 1, little-endian

_TIME = {"type": "object", "title": "time",
         "properties": {"sec": {"type": "integer", "minimum": 0},
                        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}

SCHEMAS = {
    "foxglove.Grid": {
        "title": "foxglove.Grid", "description": "A 2D grid of data", "type": "object",
        "properties": {
            "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE,
            "column_count": {"type": "integer", "minimum": 0},
            "cell_size": {"type": "object", "properties": {"x": {"type": "number"},
                                                           "y": {"type": "number"}}},
            "row_stride": {"type": "integer", "minimum": 0},
            "cell_stride": {"type": "integer", "minimum": 0},
            "fields": {"type": "array", "items": {"type": "object", "properties": {
                "name": {"type": "string"}, "offset": {"type": "integer", "minimum": 0},
                "type": {"type": "integer", "description": "foxglove.NumericType: 1 = UINT8"}}}},
            "data": {"type": "string", "contentEncoding": "base64"}}},
    "foxglove.PoseInFrame": {
        "title": "foxglove.PoseInFrame", "description": "A timestamped pose in a named frame",
        "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}},
    "foxglove.FrameTransform": {
        "title": "foxglove.FrameTransform", "description": "A transform between two frames",
        "type": "object",
        "properties": {"timestamp": _TIME, "parent_frame_id": {"type": "string"},
                       "child_frame_id": {"type": "string"}, "translation": _VEC3,
                       "rotation": _QUAT}},
}

NUMERIC_UINT8 = 1


def _stamp(t: float) -> dict:
    sec = int(math.floor(max(t, 0.0)))
    return {"sec": sec, "nsec": min(int(round((max(t, 0.0) - sec) * 1e9)), 999_999_999)}


def _yaw(phi: float) -> dict:
    return {"x": 0.0, "y": 0.0, "z": math.sin(phi / 2), "w": math.cos(phi / 2)}


class McapRecorder:
    """Thread-safe writer; log times are mission-clock nanoseconds. Bounded: a raw payload
    longer than max_payload bytes is not recorded, nor a message on a new topic once
    max_channels topics exist; both are counted in `skipped` (by "too_large", "channels")."""

    def __init__(self, path: str | Path, frame: str = "arena", max_payload: int = 64 * 1024,
                 max_channels: int = 512):
        self.path = Path(path)
        self.frame = frame
        self.max_payload = max_payload
        self.max_channels = max_channels
        self.skipped: dict[str, int] = {"too_large": 0, "channels": 0}
        self._f = open(self.path, "wb")
        # Small chunks: a SIGKILL loses at most the open chunk (readers recover the rest).
        self._w = Writer(self._f, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="epuck-mas state_server")
        self._lock = threading.Lock()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[int, int] = {}
        self._closed = False

    def _channel(self, topic: str, schema: str | None) -> int | None:
        ch = self._channels.get(topic)
        if ch is not None:
            return ch
        if len(self._channels) >= self.max_channels:
            return None
        if schema is None:
            ch = self._w.register_channel(topic=topic, message_encoding=RAW_ENCODING, schema_id=0)
        else:
            sid = self._schemas.get(schema)
            if sid is None:
                sid = self._w.register_schema(name=schema, encoding="jsonschema",
                                              data=json.dumps(SCHEMAS[schema]).encode())
                self._schemas[schema] = sid
            ch = self._w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        self._channels[topic] = ch
        return ch

    def _write(self, topic: str, schema: str | None, data: bytes, t: float) -> None:
        with self._lock:
            if self._closed:
                return
            ch = self._channel(topic, schema)
            if ch is None:
                self.skipped["channels"] += 1
                return
            seq = self._seq.get(ch, 0)
            self._seq[ch] = seq + 1
            ns = int(max(t, 0.0) * 1e9)
            self._w.add_message(channel_id=ch, log_time=ns, publish_time=ns, data=data, sequence=seq)

    def raw(self, key: str, payload: bytes, t: float) -> None:
        """A bus payload exactly as it travelled, on the channel named by its key."""
        if len(payload) > self.max_payload:
            with self._lock:
                self.skipped["too_large"] += 1
            return
        self._write(key, None, bytes(payload), t)

    def pose(self, robot_id: int, x_cm: float, z_cm: float, heading: float, t: float) -> None:
        pos = {"x": x_cm / 100.0, "y": z_cm / 100.0, "z": 0.0}
        msg = {"timestamp": _stamp(t), "frame_id": self.frame,
               "pose": {"position": pos, "orientation": _yaw(heading)}}
        self._write(f"/robots/{robot_id}/pose", "foxglove.PoseInFrame", json.dumps(msg).encode(), t)
        tf = {"timestamp": _stamp(t), "parent_frame_id": self.frame,
              "child_frame_id": f"robot_{robot_id}", "translation": pos, "rotation": _yaw(heading)}
        self._write("/tf", "foxglove.FrameTransform", json.dumps(tf).encode(), t)

    def grid(self, occupancy_u8: np.ndarray, cell_cm: float, t: float,
             topic: str = "/map/occupancy") -> None:
        """The map as foxglove.Grid: grid columns run along arena x, rows along arena z (the
        array is transposed so the grid's x axis is the arena's x axis)."""
        rows, cols = occupancy_u8.shape
        data = np.ascontiguousarray(occupancy_u8.T).tobytes()
        msg = {"timestamp": _stamp(t), "frame_id": self.frame,
               "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": _yaw(0.0)},
               "column_count": rows, "cell_size": {"x": cell_cm / 100.0, "y": cell_cm / 100.0},
               "row_stride": rows, "cell_stride": 1,
               "fields": [{"name": "occupancy", "offset": 0, "type": NUMERIC_UINT8}],
               "data": base64.b64encode(data).decode("ascii")}
        self._write(topic, "foxglove.Grid", json.dumps(msg).encode(), t)

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._w.finish()
            self._f.close()

