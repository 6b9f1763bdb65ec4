"""sim:// synthetic source: rate, and bodies that drive counter-clockwise circles facing along
their path once through the motive-yup transform (heading = direction of motion)."""
from __future__ import annotations

import math

import pytest
from tb_helpers import wait_for

from tracking_bridge.sources import SourceUrlError, open_sources
from tracking_bridge.transform import FrameTransform, wrap


def test_circles_face_along_the_path(rejects):
    (src,) = open_sources(["sim://A,Rigid Body 2?rate=200&radius=0.5&speed=0.25"], rejects)
    got = []
    src.start(got.extend)
    try:
        assert wait_for(lambda: len(got) >= 60, timeout=3)
    finally:
        src.stop()
    a = [p for p in got if p.name == "A"]
    times = [p.source_time for p in a]
    assert times[1] - times[0] == pytest.approx(1 / 200)
    t = FrameTransform()
    (x0, z0, _), (x1, z1, h1) = t.apply(a[0].pos, a[0].quat), t.apply(a[10].pos, a[10].quat)
    assert math.hypot(x1, z1) == pytest.approx(50)
    assert wrap(math.atan2(z1 - z0, x1 - x0) - h1) == pytest.approx(0, abs=0.05)
    assert {p.name for p in got} == {"A", "Rigid Body 2"}
    with pytest.raises(SourceUrlError, match="rate"):
        open_sources(["sim://A?rate=0"], rejects)
