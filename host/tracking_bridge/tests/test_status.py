"""Per-body health (rate over a second, stale, untracked, never seen, rate band) and the gate
that drops untracked, NaN and all-zero samples."""
from __future__ import annotations

import math

from mas_protocol import bus

from tracking_bridge.bridge import gate
from tracking_bridge.sources import RawPose
from tracking_bridge.status import BodyHealth


def raw(pos=(0.1, 0, 0.2), quat=(0, 0, 0, 1), valid=True):
    return RawPose("A", None, pos, quat, valid, 0.0, 0.0)


def test_gate_reasons():
    assert gate(raw()) is None
    assert gate(raw(valid=False)) == "untracked"
    assert gate(raw(pos=(math.nan, 0, 0))) == "non_finite"
    assert gate(raw(quat=(0, math.inf, 0, 1))) == "non_finite"
    assert gate(raw(pos=(0.0, 0.0, 0.0))) == "all_zero"            # Motive "Zero When Untracked"
    assert gate(raw(pos=(0.0, 0.0, 0.0), quat=(0, 0, 0, 0))) == "all_zero"
    assert gate(raw(pos=(0.0, 0.0, 0.0), quat=(0, 0.1, 0, 0.99))) is None  # a body at the origin


def test_states_over_time():
    h = BodyHealth(3, "A", stale_after=0.5, rate_min=90, rate_max=110, created=0.0)
    st = lambda t: h.status(0, t, t)  # noqa: E731
    assert st(0.2).state == bus.TRACK_NEVER_SEEN and st(0.2).age == 0.2
    for k in range(200):                                  # 100 Hz for two seconds
        h.on_valid(1.0 + k * 0.01)
    s = st(2.995)
    assert s.state == bus.TRACK_OK and s.rate_hz == 100 and s.age < 0.01
    assert st(3.6).state == bus.TRACK_STALE               # silent for 0.6 s > 0.5 s
    h.on_rejected(3.7, untracked=True)
    assert st(3.75).state == bus.TRACK_UNTRACKED and st(3.75).rejected == 1
    for k in range(200):                                  # back, but at 50 Hz: out of the band
        h.on_valid(4.0 + k * 0.02)
    assert st(7.99).state == bus.TRACK_RATE and st(7.99).rate_hz == 50
    assert st(7.99).encode()  # a valid bus payload


def test_first_second_after_acquisition_is_not_a_rate_warning():
    h = BodyHealth(1, "A", stale_after=0.5, rate_min=90, rate_max=None, created=0.0)
    for k in range(10):
        h.on_valid(5.0 + k * 0.01)
    assert h.state(5.1) == bus.TRACK_OK
