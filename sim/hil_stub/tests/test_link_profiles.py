"""Link profiles: named ones, files measured on a robot, per-robot overrides, and clear errors
for bad ones (unknown keys, bad values, unknown names)."""
from __future__ import annotations

import math

import pytest

from hil_stub.robot.profiles import PROFILES, ProfileError, load_profile, save_profile
from hil_stub.world.loader import WorldError, default_world, world_from_dict


def test_bluetooth_reproduces_the_thesis_image_time_and_ideal_the_wire():
    assert 0.40 <= PROFILES["bluetooth"].image_seconds() <= 0.50
    assert PROFILES["ideal"].image_seconds() == pytest.approx(3205 / 11520)
    assert default_world().link.profile == "bluetooth"


def test_a_saved_profile_loads_back(tmp_path):
    p = tmp_path / "robot7.toml"
    prof = PROFILES["bluetooth"]
    save_profile(prof, p)
    back = load_profile(str(p))
    assert (back.throughput, back.latency_ms, back.jitter_ms, back.packet_bytes) == \
        (prof.throughput, prof.latency_ms, prof.jitter_ms, prof.packet_bytes)
    assert back.name == "robot7"


@pytest.mark.parametrize("text, match", [
    ("throughput = 9000\nlatncy_ms = 3\n", "unknown key 'latncy_ms'"),
    ("throughput = -1\n", "throughput > 0"),
    ("throughput = 9000\npacket_bytes = 1.5\n", "integer"),
    ("throughput = 'fast'\n", "number"),
    ("throughput = [\n", "link profile"),
])
def test_bad_profile_files_are_refused_naming_the_problem(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ProfileError, match=match):
        load_profile(str(p))


def test_world_files_name_profiles_per_world_and_per_robot():
    w = world_from_dict({"link": {"profile": "ideal"},
                         "robots": [{"id": 1, "name": "a", "start": [20, 20, 90], "link_profile": "bluetooth"}]})
    assert w.link.profile == "ideal" and w.robots[0].link_profile == "bluetooth"
    with pytest.raises(WorldError, match="link.profile"):
        world_from_dict({"link": {"profile": "wifi"}})
    with pytest.raises(WorldError, match=r"robots\[0\].link_profile"):
        world_from_dict({"robots": [{"id": 1, "name": "a", "start": [20, 20, 90], "link_profile": "nope.toml"}]})


def test_each_robot_gets_its_own_profile_in_the_hil(make_stub):
    w = default_world()
    w.robots = w.robots[:2]
    w.robots[1].link_profile = "ideal"
    st = make_stub(world=w, robots=2)
    profiles = [r["link"]["profile"] for r in st.status()["robots"]]
    assert profiles == ["bluetooth", "ideal"]
    with pytest.raises(ValueError, match="only the ideal link"):
        make_stub(world_impl="python")
    assert math.isinf(PROFILES["ideal"].throughput)
