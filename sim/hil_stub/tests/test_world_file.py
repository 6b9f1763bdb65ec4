"""World files: the thesis arena default, validation with key names, the seeded generator."""
import json
import math

import pytest

from hil_stub.world.generator import random_world
from hil_stub.world.geometry import layout_problems
from hil_stub.world.loader import WorldError, default_world, default_world_path, load_world, world_from_dict


def test_default_world_is_the_thesis_arena():
    w = default_world()
    assert (w.arena.width, w.arena.length) == (120.0, 240.0)
    assert len(w.boxes) == 6 and all(b.size == (11.0, 18.0) for b in w.boxes)
    assert len(w.cylinders) == 3 and all(abs(c.diameter - 6.5) < 0.01 for c in w.cylinders)
    assert {tuple(c.colour) for c in w.cylinders} >= {(25, 25, 25), (230, 200, 30)}
    assert [r.name for r in w.robots] == [f"epuck{i}" for i in range(1, 7)]
    assert w.robots[0].start[2] == pytest.approx(math.pi / 2)
    assert layout_problems(w) == []


@pytest.mark.parametrize("data, key", [
    ({"arena": {"widht": 100}}, "arena.widht"),
    ({"boxes": [{"centre": [30, 30]}, {"centre": [60, 60], "colr": [1, 2, 3]}]}, "boxes[1].colr"),
    ({"robotz": []}, "robotz"),
    ({"robots": [{"id": 1, "name": "a", "start": [20, 20, 0], "faults": {"lag": 1}}]}, "robots[0].faults.lag"),
])
def test_unknown_keys_are_rejected_by_name(data, key):
    with pytest.raises(WorldError, match=f"unknown key '{key}'".replace("[", r"\[").replace("]", r"\]")):
        world_from_dict(data)


@pytest.mark.parametrize("data, words", [
    ({"arena": {"width": "wide"}}, "arena.width"),
    ({"boxes": [{"centre": [30]}]}, "boxes[0].centre"),
    ({"boxes": [{"centre": [30, 30]}, {"centre": [35, 35]}]}, "overlaps"),
    ({"cylinders": [{"centre": [1, 50]}]}, "outside"),
    ({"robots": [{"id": 1, "name": "a", "start": [20, 20, 0]}, {"id": 1, "name": "b", "start": [60, 20, 0]}]}, "duplicate"),
    ({"faults": {"direction": "up"}}, "direction"),
])
def test_bad_values_are_rejected_with_the_key(data, words):
    with pytest.raises(WorldError, match=words.replace("[", r"\[").replace("]", r"\]")):
        world_from_dict(data)


def test_json_and_toml_files(tmp_path):
    spec = {"arena": {"width": 80, "length": 100},
            "boxes": [{"centre": [40, 50], "rotation": 90}],
            "robots": [{"id": 7, "name": "bot", "start": [20, 20, 180]}]}
    p = tmp_path / "w.json"
    p.write_text(json.dumps(spec))
    w = load_world(p)
    assert w.boxes[0].rotation == pytest.approx(math.pi / 2) and w.robots[0].id == 7
    bad = tmp_path / "bad.toml"
    bad.write_text("[arena]\nwidth = 100\nbogus = 1\n")
    with pytest.raises(WorldError, match=r"bad\.toml.*unknown key 'arena\.bogus'"):
        load_world(bad)
    with pytest.raises(WorldError, match="cannot read"):
        load_world(tmp_path / "missing.toml")


def test_generator_is_seeded_and_valid():
    a, b, c = random_world(5), random_world(5), random_world(6)
    assert [x.centre for x in a.boxes] == [x.centre for x in b.boxes]
    assert [x.centre for x in a.boxes] != [x.centre for x in c.boxes]
    for seed in range(8):
        w = random_world(seed)
        assert len(w.boxes) == 6 and len(w.cylinders) == 3 and len(w.robots) == 6
        assert layout_problems(w, clearance=9.0) == []


def test_shipped_noisy_world_loads():
    w = load_world(default_world_path().with_name("noisy_arena.toml"))
    assert w.robots[1].faults.latency_ms == 20.0 and w.robots[2].odometry.dB == 1.02
    assert w.mocap.heading_noise == pytest.approx(math.radians(0.3)) and w.mocap.dropout_rate == 2.0
