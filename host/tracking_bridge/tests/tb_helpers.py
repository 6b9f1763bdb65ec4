"""Helpers shared by the tracking-bridge tests (free loopback ports, waiting for a condition).
Named uniquely because pytest runs in importlib mode next to other components' tests."""
from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
COOKIE = b"vrpn: ver. 07.38  0".ljust(24, b"\0")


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


class ScriptedServer:
    """A raw VRPN server: connection k gets cookies[k], then the byte chunks of scripts[k];
    every connection but the last is closed after its script (a server going away)."""

    def __init__(self, scripts, cookies=None):
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.scripts, self.cookies = scripts, cookies or [COOKIE] * len(scripts)
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        self.conns = conns = []  # kept open until the test ends
        for cookie, script in zip(self.cookies, self.scripts):
            c, _ = self.listener.accept()
            conns.append(c)
            c.sendall(cookie)
            c.recv(24)
            for chunk in script:
                c.sendall(chunk)
            if cookie[:14] != b"vrpn: ver. 07." or script is not self.scripts[-1]:
                c.close()
        self.listener.close()
