"""Coverage: explored cells, completion thresholds (75 to 90 %), coverage count n."""
import numpy as np
import pytest

from state_server import coverage, config


@pytest.mark.parametrize("fraction,cells", [(0.75, 21600), (0.8, 23040), (0.85, 24480), (0.9, 25920)])
def test_completion_thresholds_match_appendix_b(fraction, cells):
    assert coverage.completion_cells(28800, fraction) == cells
    assert not coverage.is_complete(cells, 28800, fraction)      # Appendix B uses '>'
    assert coverage.is_complete(cells + 1, 28800, fraction)


def test_explored_means_below_04_or_above_06(cfg):
    p = np.array([[0.39, 0.4, 0.5, 0.6, 0.61, 0.0, 1.0]])
    assert coverage.explored_mask(p, cfg.coverage).tolist() == [[True, False, False, False, True, True, True]]


def test_coverage_count_n():
    v = np.zeros((10, 10), np.uint32)
    assert coverage.coverage_count(v, 0.75) == 0
    v.flat[:74] = 1
    assert coverage.coverage_count(v, 0.75) == 0                  # 74 % sampled once
    v.flat[:75] = 1
    assert coverage.coverage_count(v, 0.75) == 1
    v.flat[:75] = 3
    v.flat[:10] = 9
    assert coverage.coverage_count(v, 0.75) == 3


def test_coverage_count_matches_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(50):
        v = rng.integers(0, 12, size=(7, 13)).astype(np.uint32)
        f = rng.uniform(0.05, 1.0)
        brute = max(k for k in range(0, 13) if k == 0 or np.mean(v >= k) >= f - 1e-12)
        assert coverage.coverage_count(v, f) == brute


def test_charge_is_a_tent_with_visit_gating():
    p = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    # The map bytes robots get: q = round(254 p), charge 2 min(q, 254 - q) / 254.
    assert np.allclose(coverage.cell_charge(p), [0.0, 128 / 254, 1.0, 126 / 254, 0.0])
    q = coverage.gated_charge(p, np.array([0, 1, 2, 3, 4]), n=2, visit_gating=True)
    assert np.allclose(q, [0.0, 128 / 254, 1.0, 0.0, 0.0])


def test_metrics_screen_charge_is_the_planners_at_n_0_and_beyond():
    """Regression: the screen's own tent formula showed charge on visited cells at n = 0, where
    the planner gives them none. Both now come from the planner's code."""
    import agent_core as ac
    from mas_protocol.bus import quantise
    rng = np.random.default_rng(11)
    for n in (0, 1, 3):
        p = rng.uniform(0, 1, (30, 40))
        v = rng.integers(0, 6, (30, 40))
        params = ac.controller_preset("default").planner.charge
        params.q_max = 1.0
        pl = ac.PotentialPlanner(ac.PlannerParams(charge=params))
        pl.set_map(quantise(p), v.astype(np.uint8), coverage_count=n)
        assert np.array_equal(coverage.gated_charge(p, v, n), pl.charges().astype(np.float64))
        if params.visit_gating:
            assert np.all(coverage.gated_charge(p, v, n)[v > n] == 0.0)
    # The thesis's configuration (Appendix C) has no visit gating: charge from occupancy only.
    p, v = rng.uniform(0, 1, (8, 9)), rng.integers(0, 6, (8, 9))
    assert np.array_equal(coverage.gated_charge(p, v, 0, controller="thesis"), coverage.cell_charge(p))


def test_coverage_count_is_the_need_th_largest_count_on_random_maps():
    """Property: n equals the need-th largest visit count found by sorting."""
    import math
    rng = np.random.default_rng(7)
    for _ in range(500):
        v = rng.integers(0, rng.integers(1, 300), size=(rng.integers(1, 30), rng.integers(1, 30))).astype(np.uint16)
        frac = float(rng.uniform(0.0, 1.0))
        need = int(math.ceil(v.size * frac - 1e-9))
        want = int(v.max()) if need <= 0 else int(np.sort(v.ravel())[::-1][need - 1])
        assert coverage.coverage_count(v, frac) == want
