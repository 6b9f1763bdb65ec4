"""Table 3 statistics, censored time to complete (Kaplan-Meier, restricted mean), the curve fits
and the two-sample comparison, on hand-worked data."""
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
    assert s.ci95 == pytest.approx(3.182 * sd / 2, rel=1e-3)    # t table, 3 d.f.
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
    assert c.diff_ci95 == pytest.approx(2.776 * math.sqrt(2 / 3), rel=1e-3)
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


def test_censored_runs_count_in_the_restricted_mean_and_the_median():
    # Three runs complete in 100, 200, 300 s; the fourth is stopped at the 400 s limit.
    s = stats.survival([100.0, 200.0, 300.0, 400.0], [True, True, True, False], limit=400.0)
    assert (s.runs, s.completed, s.censored) == (4, 3, 1)
    assert s.completion_rate == 0.75
    # Wilson interval for 3 of 4 by hand: centre 0.6275, half-width 0.3269.
    assert s.completion_ci95 == pytest.approx((0.3006, 0.9544), abs=1e-3)
    # Kaplan-Meier: S = 0.75, 0.5 after 100 s and 200 s, so the median is 200 s.
    assert s.km_median == pytest.approx(200.0)
    # Restricted mean = mean of min(T, 400) = 250 s, not the completed runs' 200 s.
    assert s.rmst == pytest.approx(250.0)
    assert stats.summarise([100.0, 200.0, 300.0, None]).mean == pytest.approx(200.0)
    # Its interval: sd of (100, 200, 300, 400) = 129.1, / sqrt(4), t(3) = 3.182.
    assert s.rmst_ci95 == pytest.approx(3.182 * 129.099 / 2, rel=1e-3)


def test_kaplan_meier_median_with_most_runs_censored_or_not_reached():
    s = stats.survival([2.0, 4.0, 6.0, 10.0, 10.0], [True, True, True, False, False], limit=10.0)
    assert s.km_median == pytest.approx(6.0)          # S: 0.8, 0.6, 0.4 after 2, 4, 6 s
    assert s.rmst == pytest.approx((2 + 4 + 6 + 10 + 10) / 5)
    few = stats.survival([5.0, 10.0, 10.0], [True, False, False], limit=10.0)
    assert few.km_median is None and few.km_median_ci95[1] is None   # S stays at 2/3
    none = stats.survival([10.0, 10.0], [False, False], limit=10.0)
    assert none.completion_rate == 0 and none.km_median is None and none.rmst == pytest.approx(10.0)


def test_survival_refuses_inconsistent_runs():
    with pytest.raises(ValueError):
        stats.survival([100.0, 300.0], [True, False], limit=400.0)     # censored before the limit
    with pytest.raises(ValueError):
        stats.survival([100.0], [True, False], limit=400.0)
    with pytest.raises(ValueError):
        stats.survival([], [], limit=400.0)


def _power_law_runs(limit):
    """Runs with median t = 800 N^-1 and a log-normal spread (sigma 0.3) at 12 evenly spaced
    quantiles per N; runs beyond `limit` are censored there."""
    from scipy.stats import norm
    robots, times, done = [], [], []
    for n in (1, 2, 3, 4, 5):
        for i in range(12):
            t = 800.0 / n * math.exp(0.3 * norm.ppf((i + 0.5) / 12))
            robots.append(n)
            times.append(min(t, limit))
            done.append(t < limit)
    return robots, times, done


@pytest.mark.parametrize("kind", ["lognormal", "weibull"])
def test_aft_fit_uses_censored_runs_and_recovers_the_exponent(kind):
    robots, times, done = _power_law_runs(limit=850.0)        # censors 5 of the 12 runs at N = 1
    assert done.count(False) == 5
    f = stats.fit_aft(robots, times, done, kind)
    assert f.censored == 5 and f.n == 60
    assert f.b_ci95[0] < -1.0 < f.b_ci95[1]
    if kind == "lognormal":                                    # the model that made the data
        assert f.b == pytest.approx(-1.0, abs=0.03) and f.a == pytest.approx(800.0, rel=0.05)
    # Means over completed runs only are biased at N = 1 and flatten the power law.
    means = [stats.summarise([t for r, t, d in zip(robots, times, done) if r == n and d]).mean for n in range(1, 6)]
    assert stats.fit_power(range(1, 6), means).coeffs[1] > f.b + 0.05


def test_aft_fit_refuses_a_single_robot_count():
    with pytest.raises(ValueError, match="two robot counts"):
        stats.fit_aft([3, 3, 3], [100.0, 120.0, 130.0], [True, True, True])


@pytest.mark.parametrize("kind", ["lognormal", "weibull"])
def test_aft_fit_refuses_completions_at_one_robot_count(kind):
    # Every 1- and 2-robot run stopped at 900 s, the 3-robot runs completed: the exponent is
    # not determined (a fit would report an absurd power with an interval of thousands).
    robots = [1, 1, 2, 2, 3, 3, 3, 3]
    times = [900.0, 900.0, 900.0, 900.0, 470.0, 390.0, 650.0, 560.0]
    done = [False] * 4 + [True] * 4
    with pytest.raises(ValueError, match="two robot counts"):
        stats.fit_aft(robots, times, done, kind)
