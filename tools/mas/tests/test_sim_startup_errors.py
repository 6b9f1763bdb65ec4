"""`epuck-mas sim` reports a component that cannot start with that component's own message and
exits non-zero, leaving nothing running."""
from cli_helpers import run_cli


def _sim(tmp_path, *args, **env):
    return run_cli("sim", "--run-dir", str(tmp_path / "run"), "--quiet", *args, timeout=180, **env)


def test_bad_world_file_names_the_key(tmp_path):
    world = tmp_path / "w.toml"
    world.write_text("[arena]\nwidth = 60.0\nlenght = 90.0\n")
    r = _sim(tmp_path, "--world", str(world))
    assert r.returncode != 0
    assert "lenght" in r.stderr


def test_robot_count_out_of_range(tmp_path):
    r = _sim(tmp_path, "--robots", "0")
    assert r.returncode == 2 and "--robots" in r.stderr


def test_missing_agent_binary_is_reported_by_the_component(tmp_path):
    empty_build = tmp_path / "nobuild"
    empty_build.mkdir()
    r = _sim(tmp_path, "--robots", "1", MAS_BUILD=str(empty_build))
    assert r.returncode == 1
    assert "agent_host_1: cannot start" in r.stderr
