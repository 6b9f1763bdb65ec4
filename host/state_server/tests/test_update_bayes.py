"""The Bayes update model against equation 3-1, and its clamping limits."""
import numpy as np
import pytest

from state_server import config
from state_server.grid import OccupancyGrid
from state_server.update import SENSOR_CAMERA, SENSOR_PROX, BayesModel


def eq_3_1(prior, p_b_given_a, p_b_given_not_a):
    return p_b_given_a * prior / (p_b_given_a * prior + p_b_given_not_a * (1 - prior))


@pytest.fixture
def bayes():
    c = config.from_dict({"update": {"model": "bayes"},
                          "bayes": {"p_min": 0.001, "p_max": 0.999}})
    return c, OccupancyGrid(c.arena), BayesModel(c.update, c.bayes)


def test_proximity_hits_follow_equation_3_1(bayes):
    c, g, m = bayes
    s = c.bayes.proximity
    expected = 0.5
    for _ in range(3):
        m.observe(g, SENSOR_PROX, 7, 9)
        expected = eq_3_1(expected, s.detect, s.false_pos)
        assert g.p[7, 9] == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.7 ** 3 / (0.7 ** 3 + 0.1 ** 3))


def test_footprint_is_a_free_report(bayes):
    c, g, m = bayes
    s = c.bayes.footprint
    m.footprint(g, 60, 120)
    # B = "reported free": P(B|occupied) = 1 - detect, P(B|free) = 1 - false_pos.
    assert g.p[60, 120] == pytest.approx(eq_3_1(0.5, 1 - s.detect, 1 - s.false_pos), rel=1e-12)


def test_camera_uses_its_own_likelihoods(bayes):
    c, g, m = bayes
    s = c.bayes.camera
    m.observe(g, SENSOR_CAMERA, 50, 50)
    assert np.allclose(g.p[44:57, 44:57], eq_3_1(0.5, s.detect, s.false_pos))


def test_clamping_keeps_the_map_responsive():
    c = config.from_dict({"update": {"model": "bayes"}})
    g, m = OccupancyGrid(c.arena), BayesModel(c.update, c.bayes)
    for _ in range(50):
        m.observe(g, SENSOR_PROX, 1, 1)
    assert g.p[1, 1] == pytest.approx(c.bayes.p_max)
    # A saturated hit is undone by free evidence within a bounded number of steps.
    bound = int(np.ceil((np.log(c.bayes.p_max / (1 - c.bayes.p_max)) - np.log(0.4 / 0.6))
                        / -BayesModel.free_step(c.bayes.footprint)))
    for _ in range(bound):
        m.footprint(g, 1, 1)
    assert g.p[1, 1] < 0.4
    assert bound < 100
    assert m.fill_value(1.0) == c.bayes.p_max
