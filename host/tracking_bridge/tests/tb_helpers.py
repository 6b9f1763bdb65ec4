"""Helpers shared by the tracking-bridge tests (free loopback ports, waiting for a condition).
Named uniquely because pytest runs in importlib mode next to other components' tests."""
from __future__ import annotations

import socket
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(cond, timeout: float = 5.0, step: float = 0.01) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return bool(cond())
