"""Helpers of the end-to-end tests: run `epuck-mas` as a user would, in its own process.

Load tolerance: the tests assert on outcomes and in mission time; every wait is on a condition
(a file, a log line) with a generous wall deadline. The time scale of the mission tests is set
here only: TIME_SCALE, "auto" (the launcher measures what the machine sustains now, so a busy
machine runs the mission slower in wall time, never with a world that trails the clock).
MAS_E2E_TIME_SCALE overrides it (e.g. to try a scale by hand)."""
import json
import os
import subprocess
import sys
import threading
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SMALL_WORLD = os.path.join(os.path.dirname(__file__), "small_world.toml")

TIME_SCALE = os.environ.get("MAS_E2E_TIME_SCALE", "auto")
TIME_LIMIT_S = 900          # mission seconds: far more than the small arena needs
WALL_DEADLINE = 180.0       # s of wall time a start-up condition may take on a loaded machine


def mission_wall_budget() -> float:
    """Wall seconds a whole mission may take: its time limit at the slowest scale it may run
    at (x1 when the launcher chooses), plus start-up and shutdown."""
    try:
        scale = float(TIME_SCALE)
    except ValueError:      # "auto": the launcher picks at least x1
        scale = 1.0
    return TIME_LIMIT_S / scale + 240.0


def process_alive(pid: int) -> bool:
    """True while `pid` runs (a zombie waiting to be reaped counts as gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def agent_binary() -> str:
    build = os.environ.get("MAS_BUILD", os.path.join(REPO, "build"))
    return os.path.join(build, "host", "agent_host", "app", "agent_host")


def mas_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "mas_cli", *args]


def start_mission(run_dir, env, *extra: str, quiet: bool = True) -> subprocess.Popen:
    argv = mas_command("sim", "--robots", "2", "--world", SMALL_WORLD, "--time-scale", TIME_SCALE,
                       "--completion", "0.55", "--time-limit", str(TIME_LIMIT_S), "--run-dir", str(run_dir),
                       *(["--quiet"] if quiet else []), *extra)
    return subprocess.Popen(argv, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def finish(proc: subprocess.Popen) -> tuple[int, str]:
    out, _ = proc.communicate(timeout=mission_wall_budget())
    return proc.returncode, out


class Mission:
    """A running `epuck-mas sim` (not quiet) whose output is read as it comes, so a test can wait
    for the mission loop itself: its progress line appears only once every component is up and
    the launcher handles Ctrl-C and dropped robots."""

    def __init__(self, run_dir, env, *extra: str):
        self.run_dir = os.fspath(run_dir)
        self.proc = start_mission(run_dir, env, *extra, quiet=False)
        self._chunks: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        while True:
            chunk = self.proc.stdout.read(256)
            if not chunk:
                return
            self._chunks.append(chunk)

    def output(self) -> str:
        return "".join(self._chunks)

    def wait_running(self, deadline: float = WALL_DEADLINE) -> dict:
        """Wait for the mission loop (its first progress line) with both agents ready; return the
        pids of the components. Fails early if the mission ended."""
        end = time.monotonic() + deadline
        while True:
            assert self.proc.poll() is None, f"the mission ended while starting: {self.output()[-3000:]}"
            pids = _read_json(os.path.join(self.run_dir, "pids.json"))
            if pids and "coverage " in self.output() and all(_logged(self.run_dir, r, " ready: ") for r in (1, 2)):
                return pids
            assert time.monotonic() < end, f"the mission loop did not start within {deadline} s of wall time"
            time.sleep(0.2)

    def wait_for(self, pred, what: str, deadline: float = WALL_DEADLINE) -> None:
        """Wait until pred() holds while the mission runs; fails naming `what` if the mission ended
        or `deadline` wall seconds passed."""
        end = time.monotonic() + deadline
        while not pred():
            assert self.proc.poll() is None, f"the mission ended: {self.output()[-3000:]}"
            assert time.monotonic() < end, f"no {what} within {deadline} s: {self.output()[-3000:]}"
            time.sleep(0.1)

    def finish(self, timeout: float | None = None) -> tuple[int, str]:
        rc = self.proc.wait(timeout=timeout or mission_wall_budget())
        self._reader.join(timeout=30)
        return rc, self.output()


def _read_json(path: str):
    try:
        with open(path, encoding="utf-8") as f:
            return json.loads(f.read())
    except (FileNotFoundError, ValueError):     # not there yet, or being written
        return None


def _logged(run_dir: str, rid: int, text: str) -> bool:
    try:
        with open(os.path.join(run_dir, "logs", f"agent_host_{rid}.log"), encoding="utf-8", errors="replace") as f:
            return text in f.read()
    except FileNotFoundError:
        return False
