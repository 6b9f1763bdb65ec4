"""The thesis's increment model (Appendix B) on hand-computed cases."""
import numpy as np
import pytest

from state_server.grid import OccupancyGrid
from state_server.update import SENSOR_CAMERA, SENSOR_FREE, SENSOR_PROX, IncrementModel


def _setup(cfg):
    return OccupancyGrid(cfg.arena), IncrementModel(cfg.update)


def test_footprint_lowers_13x13_by_001_and_counts_visits(cfg):
    g, m = _setup(cfg)
    m.footprint(g, 60, 120)
    changed = np.argwhere(g.p != 0.5)
    assert changed.min(axis=0).tolist() == [54, 114] and changed.max(axis=0).tolist() == [66, 126]
    assert len(changed) == 169
    assert np.allclose(g.p[54:67, 114:127], 0.49)
    assert g.visits.sum() == 169 and g.visits[60, 120] == 1


def test_footprint_is_clipped_at_the_border_and_floored_at_zero(cfg):
    g, m = _setup(cfg)
    g.p[:] = 0.005
    m.footprint(g, 0, 239)
    assert np.count_nonzero(g.p == 0.0) == 7 * 7  # rows 0..6, cols 233..239
    assert g.p.min() == 0.0


def test_hit_adds_01_while_at_most_09(cfg):
    g, m = _setup(cfg)
    values = []
    for _ in range(7):
        m.observe(g, SENSOR_PROX, 10, 20)
        values.append(g.p[10, 20])
    # 0.5 + 4 x 0.1 in float64 is 0.8999999999999999 <= 0.9, so a fifth hit applies; then stop.
    assert np.allclose(values, [0.6, 0.7, 0.8, 0.9, 1.0, 1.0, 1.0])
    assert g.p.max() <= 1.0


def test_hit_above_ceiling_is_not_applied(cfg):
    g, m = _setup(cfg)
    g.p[3, 3] = 0.95
    m.observe(g, SENSOR_PROX, 3, 3)
    assert g.p[3, 3] == 0.95
    g.p[4, 4] = 0.9
    m.observe(g, SENSOR_PROX, 4, 4)
    assert g.p[4, 4] == 1.0


def test_camera_marks_13x13_around_target_centre(cfg):
    g, m = _setup(cfg)
    g.p[30, 40] = 0.95
    m.observe(g, SENSOR_CAMERA, 30, 40)
    raised = np.argwhere(np.isclose(g.p, 0.6))
    assert len(raised) == 168 and g.p[30, 40] == 0.95
    assert raised.min(axis=0).tolist() == [24, 34]


def test_free_claim_lowers_one_cell(cfg):
    g, m = _setup(cfg)
    m.observe(g, SENSOR_FREE, 5, 5)
    assert g.p[5, 5] == 0.49 and np.count_nonzero(g.p != 0.5) == 1


@pytest.mark.parametrize("seed", range(5))
def test_random_sequences_stay_in_range_and_move_the_right_way(cfg, seed):
    rng = np.random.default_rng(seed)
    g, m = _setup(cfg)
    for _ in range(300):
        i, j = int(rng.integers(0, g.rows)), int(rng.integers(0, g.cols))
        before = g.p.copy()
        kind = rng.integers(0, 3)
        if kind == 0:
            m.footprint(g, i, j)
            assert np.all(g.p <= before)
        else:
            m.observe(g, SENSOR_PROX if kind == 1 else SENSOR_CAMERA, i, j)
            assert np.all(g.p >= before)
        assert g.p.min() >= 0.0 and g.p.max() <= 1.0
