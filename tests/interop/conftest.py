"""Fixtures of the C++/Python Zenoh interop tests: the C++ peer program (built by CMake from
host/agent_host/bus/tools), run as a child process whose stdout lines are read with a deadline,
and a free loopback endpoint per test (never the fixed 7447)."""
from __future__ import annotations

import os
import queue
import socket
import subprocess
import threading
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PEER_REL = Path("host/agent_host/bus/zenoh_interop_peer")


def _peer_binary() -> Path:
    build = Path(os.environ.get("MAS_BUILD") or REPO / "build")
    path = build / PEER_REL
    if not path.is_file():
        pytest.fail(f"C++ interop peer not built: {path} (run cmake --build on the build tree "
                    f"or set MAS_BUILD)", pytrace=False)
    return path


class Peer:
    """One running zenoh_interop_peer; lines() come from a reader thread so reads can time out."""

    def __init__(self, binary: Path, args: list[str]):
        self.args = [str(binary), *args]
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, bufsize=1)
        self._lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.proc.stdout:
            self._lines.put(line.rstrip("\n"))
        self._lines.put(None)

    def line(self, timeout: float = 10.0) -> str:
        try:
            got = self._lines.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError(f"peer said nothing for {timeout} s: {self.args}") from None
        if got is None:
            raise AssertionError(f"peer exited ({self.proc.wait()}): {self.proc.stderr.read()}")
        return got

    def expect(self, prefix: str, timeout: float = 10.0) -> str:
        got = self.line(timeout)
        assert got.startswith(prefix), f"expected {prefix!r} from the C++ peer, got {got!r}"
        return got

    def finish(self, timeout: float = 15.0) -> int:
        return self.proc.wait(timeout=timeout)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@pytest.fixture
def cpp_peer():
    binary = _peer_binary()
    started: list[Peer] = []

    def start(*args: str) -> Peer:
        p = Peer(binary, list(args))
        started.append(p)
        return p

    yield start
    for p in started:
        p.kill()

