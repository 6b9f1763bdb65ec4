"""Shared fixtures of the protocol tests: the bus vectors and the field view of a decoded bus
message that bus.vec's field names refer to (its header lists the derived ones)."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from mas_protocol import bus, vectors

# f64 fields of bus.md; every other float field is f32 and compares as float32.
F64_FIELDS = {"source_time", "stamp", "mission_time"}


def bus_fields(msg) -> dict:
    """Field name -> value of a decoded message, as bus.vec names them."""
    if isinstance(msg, bus.MapMsg):
        f = {k: getattr(msg, k) for k in ("epoch", "seq", "stamp", "rows", "cols", "cell_size",
                                          "origin_x", "origin_z", "coverage_count",
                                          "explored_fraction", "step", "encoding")}
        f["robot_id"] = bus.NO_ROBOT
        f["planes"] = msg.planes
        f["occupancy"] = msg.occupancy.ravel().tolist() if msg.occupancy.size <= 64 else None
        f["occupancy_sum"] = int(msg.occupancy.sum(dtype=np.int64))
        if msg.visits is not None:
            f["visits"] = msg.visits.ravel().tolist() if msg.visits.size <= 64 else None
            f["visits_sum"] = int(msg.visits.sum(dtype=np.int64))
        f["data_len"] = len(msg.encode()) - 52
        return f
    f = {k: v for k, v in vars(msg).items() if k != "entries"}
    if isinstance(msg, bus.ObsAck):
        f["acked"] = list(msg.acked)
    if isinstance(msg, bus.Observation):
        f["count"] = len(msg.entries)
        for i, e in enumerate(msg.entries):
            f.update({f"e{i}_sensor": e.sensor, f"e{i}_index": e.index, f"e{i}_x": e.x,
                      f"e{i}_z": e.z})
    return f


def same_value(key: str, expected, actual) -> bool:
    if isinstance(actual, bool):
        actual = int(actual)
    if isinstance(expected, float):
        if key in F64_FIELDS:
            return float(actual) == expected
        as32 = lambda v: struct.unpack("<f", struct.pack("<f", v))[0]  # noqa: E731
        return as32(float(actual)) == as32(expected)
    if isinstance(expected, int) and isinstance(actual, float):
        return actual == expected
    if isinstance(expected, int) and isinstance(actual, list):
        return actual == [expected]
    return expected == actual


def mismatches(vec: vectors.Vector, msg) -> list[str]:
    got = bus_fields(msg)
    bad = []
    for key, want in vec.fields.items():
        if key not in got:
            bad.append(f"{key}: not produced by the decoder")
        elif not same_value(key, want, got[key]):
            bad.append(f"{key}: want {want!r}, got {got[key]!r}")
    return bad


@pytest.fixture(scope="session")
def field_mismatches():
    """mismatches(vec, msg) -> list of "field: want .., got .." (empty when all match)."""
    return mismatches
