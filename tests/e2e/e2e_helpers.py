"""Helpers of the end-to-end tests: run `epuck-mas` as a user would, in its own process."""
import os
import subprocess
import sys

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SMALL_WORLD = os.path.join(os.path.dirname(__file__), "small_world.toml")


def agent_binary() -> str:
    build = os.environ.get("MAS_BUILD", os.path.join(REPO, "build"))
    return os.path.join(build, "host", "agent_host", "app", "agent_host")


def mas_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "mas_cli", *args]


def start_mission(run_dir, env, *extra: str) -> subprocess.Popen:
    argv = mas_command("sim", "--robots", "2", "--world", SMALL_WORLD, "--time-scale", "5",
                       "--completion", "0.55", "--time-limit", "900", "--run-dir", str(run_dir),
                       "--quiet", *extra)
    return subprocess.Popen(argv, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
