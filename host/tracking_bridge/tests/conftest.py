"""Fixtures for the tracking-bridge tests: import paths, a rejection counter, a free Zenoh
endpoint."""
from __future__ import annotations

import logging
import sys
from pathlib import Path

import pytest

_here = Path(__file__).resolve()
_repo = _here.parents[3]
for _p in (_here.parent, _here.parents[1], _repo / "protocol" / "python", _repo / "sim" / "hil_stub"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from mas_protocol.rejects import RejectCounter  # noqa: E402
from tb_helpers import free_port  # noqa: E402


@pytest.fixture
def rejects() -> RejectCounter:
    return RejectCounter(logging.getLogger("test.rejects"), interval=0.0)


@pytest.fixture
def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"
