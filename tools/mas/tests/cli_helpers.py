"""Runs `epuck-mas` in a child process, as a user would, with this clone's tool on the path."""
import os
import subprocess
import sys

from mas_cli import components

PKG = os.path.dirname(os.path.dirname(components.__file__))


def cli_env(**overrides: str) -> dict[str, str]:
    env = dict(os.environ, **overrides)
    env["PYTHONPATH"] = os.pathsep.join([PKG, env.get("PYTHONPATH", "")])
    return env


def run_cli(*args: str, timeout: float = 120, **env_overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mas_cli", *args], capture_output=True, text=True,
                          env=cli_env(**env_overrides), timeout=timeout)
