"""Runs `epuck-mas` in a child process, as a user would, with this clone's tool on the path."""
import os
import signal
import subprocess
import sys
import time

from mas_cli import components

PKG = os.path.dirname(os.path.dirname(components.__file__))
REPO = os.path.dirname(os.path.dirname(PKG))
SMALL_WORLD = os.path.join(REPO, "tests", "e2e", "small_world.toml")   # the end-to-end tests' 60 x 90 cm arena


def cli_env(**overrides: str) -> dict[str, str]:
    env = dict(os.environ, **overrides)
    env["PYTHONPATH"] = os.pathsep.join([PKG, env.get("PYTHONPATH", "")])
    return env


def run_cli(*args: str, timeout: float = 120, **env_overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mas_cli", *args], capture_output=True, text=True,
                          env=cli_env(**env_overrides), timeout=timeout)


class HilProcess:
    """The HIL stub in a child process at x1 (`hil_stub ...` with the given arguments), started
    once its ready line is printed: `tty` maps robot id -> pty path, `vrpn` is host:port,
    `control` the control socket; `send` runs a control command; `stop` ends it and checks that
    nothing it started is left running."""

    def __init__(self, tmp, *args: str):
        self.dir = tmp
        tmp.mkdir(parents=True, exist_ok=True)
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "hil_stub", "--time-scale", "1", "--vrpn-port", "0",
             "--run-dir", str(tmp / "hil"), "--no-priority", "--boot-window", "0.05", *args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=cli_env())
        self.lines: list[str] = []
        end = time.monotonic() + 90
        while time.monotonic() < end:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line.strip())
            if line.startswith("hil_stub ready"):
                break
        if not self.lines or self.lines[-1] != "hil_stub ready":
            self.stop()
            raise RuntimeError("the HIL stub did not start:\n" + "\n".join(self.lines))
        ptys, (host, port) = components.parse_hil_ready(self.lines)
        self.tty = {rid: path for rid, (_, path) in ptys.items()}
        self.vrpn = f"{host}:{port}"
        self.control = components.hil_control_path(self.lines)
        time.sleep(0.3)                          # the firmwares boot (0.05 s window)

    def send(self, line: str) -> dict:
        from hil_stub.control import send_command
        reply = send_command(self.control, line)
        assert reply["ok"], reply
        return reply

    def stop(self) -> None:
        from procs import wait_none_with
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc.stdout.close()
        assert wait_none_with(str(self.dir / "hil")) == []
