"""Shared fixtures for the state-server tests: import paths, free loopback ports, configs, an
in-process server on a real Zenoh session."""
from __future__ import annotations

import socket
import sys
from pathlib import Path

import pytest

_here = Path(__file__).resolve()
for _p in (_here.parent, _here.parents[1], _here.parents[3] / "protocol" / "python"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from state_server import config as _config  # noqa: E402


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
def cfg() -> _config.Config:
    return _config.Config().validate()


@pytest.fixture
def live_server(tmp_path, endpoint):
    """Start a StateServer in a thread on a free port; yields a factory taking options."""
    from zbus import InProcessServer
    servers = []

    def start(**kw):
        s = InProcessServer(endpoint, tmp_path / f"run{len(servers)}", **kw)
        servers.append(s)
        return s

    yield start
    for s in servers:
        s.stop()
