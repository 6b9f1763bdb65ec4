"""Process supervision for a mission: start each component as its own process with its log in
the run folder, wait for its ready line, notice when it dies, and stop everything in order.

No orphans: each component runs in its own process group, which stop() signals (SIGINT, then
SIGTERM, SIGKILL); on Linux each component also gets SIGTERM from the kernel if the tool
itself dies (killed with SIGKILL, crashed), so nothing outlives the tool. The log-copy
threads survive a full or read-only disk: they keep reading the component's output (so it
never blocks on a full pipe), keep the tail in memory, and note the log error once."""
from __future__ import annotations

import ctypes
import errno
import os
import re
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field


class ComponentError(RuntimeError):
    """A component that could not start; the message carries the component's own error."""


_PR_SET_PDEATHSIG = 1
try:
    _libc = ctypes.CDLL(None, use_errno=True) if os.uname().sysname == "Linux" else None
except OSError:
    _libc = None


def _child_setup(parent: int) -> None:
    """In the child, before exec: die with the tool (SIGTERM: components stop their robots)."""
    if _libc is not None:
        _libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent:      # the tool died before prctl took effect
            os._exit(1)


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
    log_error: str | None = None          # why the log file could not be written, once it failed
    _log: object = None
    _eof: threading.Event = field(default_factory=threading.Event)

    def start(self) -> None:
        try:
            os.makedirs(os.path.dirname(self.log_path), exist_ok=True)
            self._log = open(self.log_path, "a", buffering=1, encoding="utf-8")
        except OSError as e:
            raise ComponentError(f"{self.name}: cannot write its log {self.log_path}: "
                                 f"{e.strerror or e}") from None
        self._write_log(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} start: {' '.join(self.argv)}\n")
        parent = os.getpid()
        try:
            self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, env={**os.environ, **self.env},
                                         text=True, bufsize=1, errors="replace", start_new_session=True,
                                         preexec_fn=lambda: _child_setup(parent))
        except (OSError, subprocess.SubprocessError) as e:
            raise ComponentError(f"{self.name}: cannot start {self.argv[0]}: {e}") from None
        threading.Thread(target=self._pump, name=f"log-{self.name}", daemon=True).start()

    def _write_log(self, text: str) -> None:
        """Append to the log file; a disk error is noted once and the copy goes on in memory."""
        if self.log_error is not None or self._log is None:
            return
        try:
            self._log.write(text)
        except (OSError, ValueError) as e:
            self.log_error = os.strerror(e.errno) if getattr(e, "errno", None) else str(e)

    def _pump(self) -> None:
        try:
            self._pump_lines()
        finally:
            self._eof.set()
            self._ready_evt.set()      # EOF: wake a waiter, which then sees the exit

    def _pump_lines(self) -> None:
        assert self.proc and self.proc.stdout
        pat = re.compile(self.ready) if self.ready else None
        for line in self.proc.stdout:
            self._write_log(line)
            self.lines.append(line.rstrip("\n"))
            if len(self.lines) > 2000:
                del self.lines[:1000]
            if pat and not self._ready_evt.is_set():
                m = pat.search(line)
                if m:
                    self._match = m
                    self._ready_evt.set()

    def wait_ready(self, timeout: float) -> re.Match | None:
        """Wait for the ready line; a component that exits first is reported at once with its
        status and the tail of its output (its own error), not after the timeout."""
        if not self.ready:
            return None
        end = time.monotonic() + timeout
        while not self._ready_evt.wait(0.1):
            if self.proc is not None and self.proc.poll() is not None:
                self._eof.wait(1.0)    # the last lines (a child may hold the pipe: not forever)
                break
            if time.monotonic() >= end:
                break
        if self._match:
            return self._match
        rc = None
        if self.proc is not None:
            # Output ended (EOF) a moment before the exit: wait for it, so the report says
            # "exited with status N" and not "not ready" (that was a false timeout).
            try:
                rc = self.proc.wait(5.0 if self._eof.is_set() else 0.0)
            except subprocess.TimeoutExpired:
                rc = None
        tail = "\n    ".join(self.lines[-12:]) or "(no output)"
        if rc is not None:
            raise ComponentError(f"{self.name} exited with status {rc} before it was ready:\n    {tail}")
        raise ComponentError(f"{self.name} not ready after {timeout:.0f} s:\n    {tail}")

    def ready_line(self) -> str:
        """The output line that matched the ready pattern ("" before one did)."""
        return self._match.string.rstrip("\n") if self._match else ""

    def tail(self, n: int = 12) -> str:
        return "\n".join(self.lines[-n:])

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
            except PermissionError:
                self.proc.send_signal(sig)
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        # The leader is gone: anything it left in its process group goes too (the group id
        # stays reserved while a member lives, so this cannot hit an unrelated process).
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.proc.pid, sig)
            except OSError as e:
                if e.errno not in (errno.ESRCH, errno.EPERM):
                    raise
                break
            time.sleep(0.5)
        rc = self.proc.poll()
        self._write_log(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} exit status {rc}\n")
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

    def restart(self, comp: Component, ready_timeout: float = 60.0) -> Component:
        """A fresh process of a dead component in its place: the same command, environment,
        log (appended) and ready line. Raises ComponentError (with the component's own error)
        if it does not come up."""
        new = Component(comp.name, comp.argv, comp.log_path, comp.env, comp.ready)
        self.components[self.components.index(comp)] = new
        new.start()
        new.wait_ready(ready_timeout)
        return new

    def stop_all(self, order: list[Component] | None = None, timeout: float = 10.0) -> None:
        """Stop every component; one that fails to stop never keeps the others running. Ctrl-C
        and SIGTERM are held off meanwhile (a second Ctrl-C must not leave orphans)."""
        held = _hold_signals()
        try:
            comps = list(order or reversed(self.components))
            comps += [c for c in self.components if c not in comps]
            for c in comps:
                try:
                    c.stop(timeout)
                except Exception as e:      # never leave the rest running
                    if c.proc is not None and c.proc.poll() is None:
                        try:
                            os.killpg(c.proc.pid, signal.SIGKILL)
                        except OSError:
                            pass
                    print(f"warning: stopping {c.name}: {e}", flush=True)
        finally:
            _restore_signals(held)


def _hold_signals() -> dict:
    """Ignore SIGINT/SIGTERM (main thread only); returns what to restore."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    held = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            held[sig] = signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):
            pass
    return held


def _restore_signals(held: dict) -> None:
    for sig, old in held.items():
        try:
            signal.signal(sig, old)
        except (ValueError, OSError, TypeError):
            pass


def term_as_interrupt() -> None:
    """SIGTERM raises KeyboardInterrupt like Ctrl-C (main thread), so a start-up interrupted by
    either stops what already runs instead of leaving it behind."""
    def _raise(_sig, _frame):
        raise KeyboardInterrupt
    try:
        signal.signal(signal.SIGTERM, _raise)
    except ValueError:
        pass


@dataclass
class Restart:
    """One restart of a component, for summary.json: when it died (mission seconds), how it
    exited, and how long the mission was without it (wall seconds, death noticed to ready)."""
    component: str
    died_at_mission_s: float
    exit_status: int | None
    recovery_s: float | None = None      # None: it did not come up again
    error: str | None = None
    waiting: str | None = None           # up, but waiting for what it needs (an agent's device)

    def record(self) -> dict:
        out = {"component": self.component, "died_at_mission_s": round(self.died_at_mission_s, 2),
               "exit_status": self.exit_status,
               "recovery_s": None if self.recovery_s is None else round(self.recovery_s, 2)}
        if self.error:
            out["error"] = self.error
        if self.waiting:
            out["waiting"] = self.waiting
        return out


class Restarter:
    """Restarts dead components that can resume where they were (the state server, from its
    journal): at once, at most `max_restarts` times each per mission (a component that keeps
    dying is a fault to report, not to hide). `poll()` is called from the mission loop."""

    def __init__(self, sup: Supervisor, names: tuple[str, ...] = ("state_server",), max_restarts: int = 3,
                 ready_timeout: float = 60.0, log=print):
        self.sup = sup
        self.names = names
        self.max_restarts = max_restarts
        self.ready_timeout = ready_timeout
        self.log = log
        self.restarts: list[Restart] = []

    def count(self, name: str) -> int:
        return sum(1 for r in self.restarts if r.component == name)

    def can_restart(self, comp: Component) -> bool:
        return comp.name in self.names and not comp.stopping and self.count(comp.name) < self.max_restarts

    def restart(self, comp: Component, mission_s: float) -> Component | None:
        """Restarts `comp` (dead); the new component, or None when it did not come up (the
        Restart record says why)."""
        t0 = time.monotonic()
        r = Restart(comp.name, mission_s, comp.returncode())
        self.restarts.append(r)
        self.log(f"\n{comp.name} exited with status {r.exit_status} at mission {mission_s:.1f} s: restarting it "
                 f"({self.count(comp.name)} of at most {self.max_restarts})", flush=True)
        try:
            new = self.sup.restart(comp, self.ready_timeout)
        except ComponentError as e:
            r.error = str(e).splitlines()[0]
            self.log(f"{comp.name} did not come up again: {e}", flush=True)
            return None
        r.recovery_s = time.monotonic() - t0
        line = new.ready_line()
        if "waiting for its device" in line:
            # An agent host whose robot's device is not there (a hung-up pty): it stays up and
            # waits (link.device_wait_s); its robot stays absent (LinkWatch) until the link is up.
            r.waiting = "its device"
            self.log(f"{comp.name} up again after {r.recovery_s:.1f} s, waiting for its device "
                     f"(log: {new.log_path})", flush=True)
        else:
            self.log(f"{comp.name} back after {r.recovery_s:.1f} s (log: {new.log_path})", flush=True)
        return new

    def records(self) -> list[dict]:
        return [r.record() for r in self.restarts]


class LinkWatch:
    """Robots whose agent host lives on but whose robot is gone: telemetry saying the serial
    link is not up, or no telemetry at all, for `lost_after_s` mission seconds. update() returns
    the robots newly lost (with why) and those back again."""

    LINK_UP = 1

    def __init__(self, robots: list[int], now: float, lost_after_s: float = 15.0):
        self.lost_after_s = lost_after_s
        self._up_at = {r: now for r in robots}        # last mission time the link was seen up
        self._seen_at = {r: now for r in robots}      # last mission time telemetry arrived
        self._last: dict[int, object] = {}
        self.lost: dict[int, str] = {}

    def update(self, telemetry: dict[int, object], now: float) -> tuple[dict[int, str], list[int]]:
        newly, back = {}, []
        for rid in self._up_at:
            t = telemetry.get(rid)
            if t is not None and t is not self._last.get(rid):
                self._last[rid] = t
                self._seen_at[rid] = now
                if getattr(t, "link", None) == self.LINK_UP:
                    self._up_at[rid] = now
            if rid in self.lost:
                if self._up_at[rid] == now:
                    del self.lost[rid]
                    back.append(rid)
                continue
            if now - self._seen_at[rid] >= self.lost_after_s:
                why = f"no telemetry from its agent host for {now - self._seen_at[rid]:.0f} s"
            elif now - self._up_at[rid] >= self.lost_after_s:
                why = f"serial link down for {now - self._up_at[rid]:.0f} s (robot unreachable)"
            else:
                continue
            self.lost[rid] = why
            newly[rid] = why
        return newly, back
