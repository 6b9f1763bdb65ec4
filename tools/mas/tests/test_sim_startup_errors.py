"""`epuck-mas sim` reports a component that cannot start with that component's own message and
exits non-zero, leaving nothing running."""
import os
import subprocess
import sys

from mas_cli import components


def _sim(tmp_path, *args):
    env = dict(os.environ)
    pkg = os.path.dirname(os.path.dirname(components.__file__))
    env["PYTHONPATH"] = os.pathsep.join([pkg, env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-m", "mas_cli", "sim", "--run-dir", str(tmp_path / "run"), "--quiet", *args],
                          capture_output=True, text=True, env=env, timeout=120)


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
    env_build = tmp_path / "nobuild"
    env_build.mkdir()
    env = dict(os.environ, MAS_BUILD=str(env_build))
    pkg = os.path.dirname(os.path.dirname(components.__file__))
    env["PYTHONPATH"] = os.pathsep.join([pkg, env.get("PYTHONPATH", "")])
    r = subprocess.run([sys.executable, "-m", "mas_cli", "sim", "--robots", "1", "--run-dir", str(tmp_path / "run"),
                        "--quiet"], capture_output=True, text=True, env=env, timeout=180)
    assert r.returncode == 1
    assert "agent_host_1: cannot start" in r.stderr
