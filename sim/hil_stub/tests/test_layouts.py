"""Layout families: seeded, valid, fully reachable by a 7 cm robot, written as world files the
loader reads back; and the reachability check itself on hand-made arenas."""
import functools
import math
import statistics

import pytest

from hil_stub.world import layouts, reach
from hil_stub.world import model as m
from hil_stub.world.geometry import layout_problems
from hil_stub.world.loader import default_world, world_from_dict
from hil_stub.world.loader import load_world


_gen = functools.lru_cache(maxsize=None)(layouts.generate)


def _robot(x, z, rid=1):
    return m.Robot(rid, f"epuck{rid}", (x, z, 0.0))


@pytest.mark.parametrize("cls", layouts.CLASSES)
def test_every_class_gives_valid_reachable_layouts(cls):
    for seed in range(1, 5):
        lay = _gen(cls, seed)
        w = lay.world
        assert (w.arena.width, w.arena.length) == (120.0, 240.0)
        assert layout_problems(w) == []
        r = reach.check(w)
        assert r.ok, r.problems
        assert r.reachable_cells == r.centre_cells and r.unswept_cells == 0
        assert len(w.robots) == layouts.ROBOTS and len(w.cylinders) == 3


def test_classes_have_their_features():
    walls = {c: [len(_gen(c, s).world.walls) for s in range(1, 5)] for c in layouts.CLASSES}
    boxes = {c: [len(_gen(c, s).world.boxes) for s in range(1, 5)] for c in layouts.CLASSES}
    assert all(n == 0 for n in walls["open"] + walls["clutter"])
    assert all(n >= 6 for n in walls["rooms"]) and all(n >= 3 for n in walls["corridors"])
    assert all(n >= 10 for n in walls["maze"])
    assert min(boxes["clutter"]) >= 9 and max(boxes["open"]) <= 8

    def nearest(cls):            # median distance from a box to its nearest neighbour
        d = []
        for s in range(1, 5):
            bs = _gen(cls, s).world.boxes
            d += [min(math.dist(b.centre, o.centre) for o in bs if o is not b) for b in bs]
        return statistics.median(d)
    assert nearest("clutter") < 0.8 * nearest("open")


def test_same_seed_same_layout_other_seed_other_layout():
    for cls in layouts.CLASSES:
        a, b, c = (layouts.world_table(layouts.generate(cls, s).world) for s in (4, 4, 5))
        assert a == b
        assert a != c


def test_layout_file_reads_back_to_the_same_layout(tmp_path):
    for cls in layouts.CLASSES:
        lay = _gen(cls, 2)
        p = tmp_path / f"{lay.name}.toml"
        p.write_text(layouts.to_toml(lay), encoding="utf-8")
        back = load_world(p)
        assert layouts.world_table(back) == layouts.world_table(lay.world)
        assert reach.check(back).ok


def test_a_failing_candidate_is_drawn_again(monkeypatch):
    calls = []

    def sealed_first(w, rng):
        calls.append(1)
        if len(calls) == 1:      # a wall across the whole arena: the far half is cut off
            w.walls.append(m.Wall((0.0, 120.0), (120.0, 120.0), 2.0))

    monkeypatch.setitem(layouts._MAKERS, "open", sealed_first)
    lay = layouts.generate("open", 1)
    assert lay.attempt == 1 and lay.world.walls == []


def test_unknown_class_and_bad_specs_are_refused():
    with pytest.raises(ValueError, match="unknown layout class 'mazes'"):
        layouts.generate("mazes", 1)
    assert layouts.parse_spec("maze:3,rooms:2-4") == [("maze", [1, 2, 3]), ("rooms", [2, 3, 4])]
    for bad in ("maze", "maze:x", "hall:3", "maze:0", ""):
        with pytest.raises(ValueError):
            layouts.parse_spec(bad)


def test_thesis_arena_is_fully_reachable():
    assert reach.check(default_world()).ok


def test_a_wall_across_the_arena_cuts_off_the_far_side():
    w = m.World(walls=[m.Wall((0.0, 120.0), (120.0, 120.0), 2.0)], robots=[_robot(60, 20)])
    r = reach.check(w)
    assert not r.ok and any("cannot be reached" in p for p in r.problems)
    # About half of the arena's centre cells are on the far side.
    assert r.reachable_cells == pytest.approx(r.centre_cells / 2, rel=0.05)


def test_a_doorway_narrower_than_the_robot_is_closed_and_a_wide_one_open():
    def with_door(width):
        return m.World(walls=[m.Wall((0.0, 120.0), (60.0 - width / 2, 120.0), 1.0),
                              m.Wall((60.0 + width / 2, 120.0), (120.0, 120.0), 1.0)],
                       robots=[_robot(60, 20)])
    assert not reach.check(with_door(6.0)).ok          # 6 cm of air for a 7 cm robot
    assert reach.check(with_door(12.0)).ok


def test_robots_starting_in_separate_rooms_are_reported():
    w = m.World(walls=[m.Wall((0.0, 120.0), (120.0, 120.0), 2.0)], robots=[_robot(60, 20), _robot(60, 200, 2)])
    r = reach.check(w)
    assert "the robots start in separate regions" in r.problems


def test_a_slot_a_robot_cannot_enter_leaves_floor_unswept():
    # A 5 cm wide, 40 cm deep slot between two walls: the robot's centre never gets in, and
    # the slot's floor is further than the footprint from anywhere it can go.
    w = m.World(walls=[m.Wall((50.0, 0.0), (50.0, 40.0), 1.0), m.Wall((56.0, 0.0), (56.0, 40.0), 1.0)],
                robots=[_robot(20, 100)])
    r = reach.check(w)
    assert any("no robot footprint can cover" in p for p in r.problems)
    assert r.reachable_cells == r.centre_cells


def test_a_start_inside_a_box_is_reported():
    w = world_from_dict({"boxes": [{"centre": [60, 60]}], "robots": []})
    w.robots = [_robot(60, 60)]
    assert "robots[0] starts where a robot does not fit" in reach.check(w).problems


def test_command_writes_layout_files_that_load(tmp_path, capsys):
    assert layouts.main(["rooms:2", "--out", str(tmp_path), "--png", str(tmp_path / "l.png")]) == 0
    for s in (1, 2):
        back = load_world(tmp_path / f"rooms-{s}.toml")
        assert layouts.world_table(back) == layouts.world_table(_gen("rooms", s).world)
    assert (tmp_path / "l.png").stat().st_size > 1000
    assert layouts.main(["hall:2"]) == 2
    assert "unknown class 'hall'" in capsys.readouterr().err
