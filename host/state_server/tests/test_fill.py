"""Object fill (Table 2) on constructed maps: box, breached hollow object, border blob, large
unknown region, blob size limits."""
import numpy as np
import pytest

from state_server import config
from state_server.fill import fill_mask, object_fill


def explored_arena(cfg):
    """Everything free (as after exploration) except what a test draws."""
    return np.full((cfg.arena.rows, cfg.arena.cols), 0.1)


def box(p, r0, c0, h, w, wall=1.0, inside=0.5):
    p[r0:r0 + h, c0:c0 + w] = wall
    p[r0 + 1:r0 + h - 1, c0 + 1:c0 + w - 1] = inside


def test_fully_sensed_box_is_filled(cfg):
    p = explored_arena(cfg)
    box(p, 40, 60, 11, 17)                       # 187 cells: the thesis's 11 x 17 cm box
    r = object_fill(p, cfg.fill)
    assert r.filled == 1 and r.cells == 187
    assert np.all(p[40:51, 60:77] == 1.0) and np.count_nonzero(p == 1.0) == 187


def test_unknown_blob_without_a_hit_is_not_filled(cfg):
    p = explored_arena(cfg)
    box(p, 40, 60, 11, 17, wall=0.5)
    assert object_fill(p, cfg.fill).filled == 0 and np.count_nonzero(p == 0.5) == 187


def test_blob_touching_the_border_is_not_filled(cfg):
    p = explored_arena(cfg)
    box(p, 0, 60, 11, 17)
    assert object_fill(p, cfg.fill).filled == 0 and np.count_nonzero(p == 0.5) > 0


def test_small_and_large_blobs_are_dropped(cfg):
    p = explored_arena(cfg)
    box(p, 10, 10, 11, 11)                       # 121 cells < 125
    p[60:90, 100:130] = 0.5                      # 900-cell unknown region ...
    p[60, 100:130] = 0.9                         # ... with a hit on its edge: still >= 800
    r = object_fill(p, cfg.fill)
    assert r.filled == 0 and r.blobs == 1
    assert np.count_nonzero(p[11:20, 11:20] == 0.5) == 81


def test_large_unknown_region_at_start_is_untouched(cfg):
    p = np.full((cfg.arena.rows, cfg.arena.cols), 0.5)
    p[60, 120] = 0.9
    before = p.copy()
    assert object_fill(p, cfg.fill).cells == 0 and np.array_equal(p, before)


def hollow_with_breach(cfg):
    """A 30 x 30 hollow object, wall 2 cells, with a 6-cell breach; robots entered through it
    and freed part of the interior; the far side of the interior is still unknown."""
    p = explored_arena(cfg)
    r0, c0 = 40, 100
    p[r0:r0 + 30, c0:c0 + 30] = 0.9
    p[r0 + 2:r0 + 28, c0 + 2:c0 + 28] = 0.2      # interior explored through the breach
    p[r0 + 2:r0 + 8, c0 + 2:c0 + 28] = 0.5       # a strip far from the breach never sampled
    p[r0 + 28:r0 + 30, c0 + 12:c0 + 18] = 0.1    # breach in the near wall
    return p, (slice(r0 + 8, r0 + 28), slice(c0 + 2, c0 + 28))


def test_hollow_object_with_a_breach_keeps_its_free_interior(cfg):
    p, interior = hollow_with_breach(cfg)
    object_fill(p, cfg.fill)
    assert np.all(p[interior] == 0.2)
    assert np.all(p[68:70, 112:118] == 0.1)      # the breach stays open: robots can get in


def test_breached_blob_is_rejected_by_the_solidity_option(cfg):
    p, _ = hollow_with_breach(cfg)
    thesis = fill_mask(p, cfg.fill)[1]
    strict = config.from_dict({"fill": {"min_solidity": 0.6}}).fill
    mask, r = fill_mask(p, strict)
    assert thesis.filled == 1 and r.filled == 0 and not mask.any()
    q = explored_arena(cfg)
    box(q, 40, 60, 11, 17)
    assert fill_mask(q, strict)[1].filled == 1   # a convex box still fills


def test_fill_is_idempotent(cfg):
    p = explored_arena(cfg)
    box(p, 40, 60, 11, 17)
    object_fill(p, cfg.fill)
    after = p.copy()
    object_fill(p, cfg.fill)
    assert np.array_equal(p, after)


@pytest.mark.parametrize("shape", [(120, 240), (300, 500)])
def test_random_maps_only_change_eligible_cells(shape):
    rng = np.random.default_rng(7)
    cfg = config.Config()
    p = rng.choice([0.1, 0.5, 0.9], size=shape, p=[0.6, 0.3, 0.1])
    mask, _ = fill_mask(p, cfg.fill)
    assert np.all(p[mask] > cfg.fill.threshold)
    assert not mask[0].any() and not mask[-1].any() and not mask[:, 0].any() and not mask[:, -1].any()
