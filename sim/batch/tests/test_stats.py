"""Table 3 statistics and the curve fits on hand-worked data."""
import math

import pytest

from batch_sim import stats


def test_summary_matches_hand_computation():
    s = stats.summarise([10.0, 12.0, 14.0, 30.0])
    assert s.n == 4 and s.min == 10 and s.max == 30
    assert s.mean == pytest.approx(16.5)
    sd = math.sqrt(((10 - 16.5) ** 2 + (12 - 16.5) ** 2 + (14 - 16.5) ** 2 + (30 - 16.5) ** 2) / 3)
    assert s.sd == pytest.approx(sd)
    assert s.cv == pytest.approx(sd / 16.5)
    assert s.ci95 == pytest.approx(3.182 * sd / 2)
    g = 4 / (3 * 2) * sum(((v - 16.5) / sd) ** 3 for v in (10, 12, 14, 30))
    assert s.skew == pytest.approx(g)
    assert s.rejected == [3]          # 30 is more than 50 % above the mean 16.5


def test_symmetric_data_has_no_skew_and_no_rejects():
    s = stats.summarise([9.0, 10.0, 11.0])
    assert s.skew == pytest.approx(0.0)
    assert s.rejected == []


def test_power_law_fit_recovers_exponent():
    xs = [1, 2, 3, 4, 5]
    ys = [500 * x ** -0.8 for x in xs]
    f = stats.fit_power(xs, ys)
    assert f.coeffs[0] == pytest.approx(500) and f.coeffs[1] == pytest.approx(-0.8)
    assert f.r2 == pytest.approx(1.0)


def test_cubic_fit_is_exact_on_a_cubic():
    xs = [1, 2, 3, 4, 5]
    ys = [2 * x ** 3 - x + 7 for x in xs]
    f = stats.fit_cubic(xs, ys)
    assert f(6) == pytest.approx(2 * 216 - 6 + 7)


def test_compare_on_hand_worked_samples():
    # Separated samples of 3 and 3: only the 2 extreme splits of C(6,3) = 20 are as extreme.
    c = stats.compare([1.0, 2.0, 3.0], [11.0, 12.0, 13.0])
    assert c.exact and c.diff == pytest.approx(10.0)
    assert c.p_value == pytest.approx(2 / 20)
    # Welch: both variances 1, se = sqrt(1/3 + 1/3), df = 4 -> t = 2.776
    assert c.diff_ci95 == pytest.approx(2.776 * math.sqrt(2 / 3))
    same = stats.compare([1.0, 2.0, 3.0, 4.0], [4.0, 3.0, 2.0, 1.0])
    assert same.diff == pytest.approx(0.0) and same.p_value == pytest.approx(1.0)


def test_compare_large_samples_use_seeded_draws_and_refuse_tiny_ones():
    a = [float(v) for v in range(20)]
    b = [v + 30.0 for v in a]
    c = stats.compare(a, b)
    assert not c.exact and c.p_value < 0.001
    assert stats.compare(a, b).p_value == c.p_value  # seeded
    with pytest.raises(ValueError):
        stats.compare([1.0], [1.0, 2.0])
