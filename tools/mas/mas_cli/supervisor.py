"""Process supervision for a mission: start each component as its own process with its log in
the run folder, wait for its ready line, notice when it dies, and stop everything in order."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field


class ComponentError(RuntimeError):
    """A component that could not start; the message carries the component's own error."""


@dataclass
class Component:
    name: str
    argv: list[str]
    log_path: str
    env: dict[str, str] = field(default_factory=dict)
    ready: str | None = None              # regex a stdout line must match once started
    proc: subprocess.Popen | None = None
    lines: list[str] = field(default_factory=list)
    _ready_evt: threading.Event = field(default_factory=threading.Event)
    _match: re.Match | None = None
    stopping: bool = False

    def start(self) -> None:
        os.makedirs(os.path.dirname(self.log_path), exist_ok=True)
        self._log = open(self.log_path, "a", buffering=1, encoding="utf-8")
        self._log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} start: {' '.join(self.argv)}\n")
        try:
            self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, env={**os.environ, **self.env},
                                         text=True, bufsize=1, start_new_session=True)
        except OSError as e:
            raise ComponentError(f"{self.name}: cannot start {self.argv[0]}: {e}") from None
        threading.Thread(target=self._pump, name=f"log-{self.name}", daemon=True).start()

    def _pump(self) -> None:
        assert self.proc and self.proc.stdout
        pat = re.compile(self.ready) if self.ready else None
        for line in self.proc.stdout:
            self._log.write(line)
            self.lines.append(line.rstrip("\n"))
            if len(self.lines) > 2000:
                del self.lines[:1000]
            if pat and not self._ready_evt.is_set():
                m = pat.search(line)
                if m:
                    self._match = m
                    self._ready_evt.set()
        self._ready_evt.set()          # EOF: wake a waiter, which then sees the exit

    def wait_ready(self, timeout: float) -> re.Match | None:
        if not self.ready:
            return None
        self._ready_evt.wait(timeout)
        if self._match:
            return self._match
        rc = self.proc.poll() if self.proc else None
        tail = "\n    ".join(self.lines[-12:]) or "(no output)"
        if rc is not None:
            raise ComponentError(f"{self.name} exited with status {rc} before it was ready:\n    {tail}")
        raise ComponentError(f"{self.name} not ready after {timeout:.0f} s:\n    {tail}")

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def returncode(self) -> int | None:
        return self.proc.poll() if self.proc else None

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT (components stop their robots and write their records), then SIGTERM, SIGKILL."""
        if not self.proc:
            return None
        self.stopping = True
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        rc = self.proc.poll()
        self._log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} exit status {rc}\n")
        return rc


class Supervisor:
    """Owns the components of one mission; stops them in reverse start order."""

    def __init__(self) -> None:
        self.components: list[Component] = []

    def start(self, comp: Component, ready_timeout: float = 60.0) -> re.Match | None:
        self.components.append(comp)
        comp.start()
        return comp.wait_ready(ready_timeout)

    def dead(self) -> list[Component]:
        return [c for c in self.components if not c.stopping and not c.alive()]

    def stop_all(self, order: list[Component] | None = None, timeout: float = 10.0) -> None:
        for c in order or list(reversed(self.components)):
            c.stop(timeout)
