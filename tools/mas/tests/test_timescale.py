"""`--time-scale auto`: the scale follows the measured free CPU and machine speed, stays within
its bounds, and a bad value is a clear error."""
from __future__ import annotations

import pytest

from mas_cli import timescale as T


def test_parse_takes_auto_or_a_positive_number():
    assert T.parse("auto") is None
    assert T.parse("2.5") == 2.5
    for bad in ("fast", "0", "-1", "nan", "inf"):
        with pytest.raises(ValueError, match="time-scale"):
            T.parse(bad)


def test_calibration_measures_a_positive_cost_and_load():
    per_round, others = T.calibrate(seconds=0.1)
    assert 0 < per_round < 1.0 and others >= 0.0


@pytest.mark.parametrize("others, speed_cpu, robots", [(0.0, 1.0, 3), (1.5, 1.0, 3), (0.0, 0.5, 6)])
def test_the_scale_uses_the_free_cores_and_the_speed(monkeypatch, others, speed_cpu, robots):
    monkeypatch.setattr(T.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(T, "calibrate", lambda: (T.REFERENCE_ROUND_CPU_S / speed_cpu, others))
    c = T.choose(robots)
    free = 2 - others
    want = T.MARGIN * free * speed_cpu / (T.DEMAND_BASE + T.DEMAND_PER_ROBOT * robots)
    assert c.available_cores == pytest.approx(free)
    assert c.scale == pytest.approx(max(T.SCALE_MIN, min(T.SCALE_MAX, int(want * 2) / 2)))
    assert str(robots) in c.reason and "cores free" in c.reason


def test_a_busier_machine_never_gets_a_higher_scale(monkeypatch):
    monkeypatch.setattr(T.os, "cpu_count", lambda: 2)
    scales = []
    for others in (0.0, 0.5, 1.0, 1.5, 1.9, 3.0):
        monkeypatch.setattr(T, "calibrate", lambda o=others: (T.REFERENCE_ROUND_CPU_S * 3, o))
        scales.append(T.choose(6).scale)
    assert scales == sorted(scales, reverse=True)
    assert scales[-1] == T.SCALE_MIN          # a saturated machine runs at x1, not slower
