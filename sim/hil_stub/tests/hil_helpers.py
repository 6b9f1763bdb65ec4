"""Client-side helpers for the HIL stub tests: a serial port on a robot's pty driven with the
team's serial codec (mas_protocol.serial), and a minimal VRPN TCP client (cookie, sender
descriptions, Pos_Quat). Named uniquely because pytest runs in importlib mode.

Load tolerance: every wait here is on a condition in sim time (the stub's status), with a
generous wall deadline that only bounds a hung test. A port is opened only once the robot has
booted and its link has gone quiet, so the boot banner can never race the first command."""
from __future__ import annotations

import socket
import struct
import threading
import time
from pathlib import Path

import serial
from mas_protocol import serial as sp

BANNER = sp.BANNER
WALL_DEADLINE = 60.0   # s of wall time a condition may take on a loaded machine before a test fails
QUIET_SIM_S = 0.1      # sim s without a byte to the host that count as "the link is quiet"


def _robot_status(status, rid: int) -> tuple[float, dict]:
    st = status()
    for r in st["robots"]:
        if r["id"] == rid:
            return st["sim_time"], r
    raise KeyError(f"no robot {rid} in the stub's status")


def wait_quiet(status, rid: int = 1, to_robot: int | None = None, settle: float = QUIET_SIM_S,
               deadline: float = WALL_DEADLINE) -> dict:
    """Block until robot `rid` runs its firmware (booted, not in the bootloader), its pty is up,
    it has taken `to_robot` bytes from the host in total (if given), and it has sent the host
    nothing for `settle` sim seconds (plus its added tx latency). status() is Stub.status or the
    control socket's "status" reply. Returns the robot's status."""
    end = time.monotonic() + deadline
    mark = None            # (sim time, bytes to host) when the count last changed
    while True:
        t, r = _robot_status(status, rid)
        ready = (r["boots"] >= 1 and r["bootloader"] == "off" and r["device"] is not None
                 and not r["faults"]["frozen"]
                 and (to_robot is None or r["link"]["to_robot"] >= to_robot))
        sent = r["link"]["to_host"]
        if not ready or mark is None or mark[1] != sent:
            mark = (t, sent)
        elif t - mark[0] >= settle + r["faults"]["latency_ms"] / 1000.0:
            return r
        if time.monotonic() > end:
            raise TimeoutError(f"robot {rid} not quiet within {deadline} s of wall time: {r}")
        time.sleep(0.002)


def open_port(link: str | Path, status, rid: int = 1, timeout: float = 10.0) -> serial.Serial:
    """Open a robot's pty once it has booted and its link is quiet, and drop what was sent
    before (the boot banner), so the first reply read is the reply to the first command.
    `timeout` is pyserial's read timeout (wall s): generous, it only bounds a failing read."""
    wait_quiet(status, rid)
    port = serial.Serial(str(link), 115200, timeout=timeout)
    port.reset_input_buffer()
    return port


def open_robot(stub, rid: int = 1, timeout: float = 10.0) -> serial.Serial:
    """open_port() on an in-process Stub's robot (its stable symlink)."""
    return open_port(stub.robot(rid).pty.link_path, stub.status, rid, timeout)


def read_banner(port: serial.Serial, deadline: float = WALL_DEADLINE) -> bytes:
    """Read up to and including the boot banner (whatever the port's timeout); fail if none."""
    saved, port.timeout = port.timeout, deadline
    try:
        got = port.read_until(BANNER)
    finally:
        port.timeout = saved
    assert got.endswith(BANNER), got
    return got


def boots(stub, rid: int = 1) -> tuple[float, int]:
    """(sim time, boot count) of robot `rid`, read together."""
    t, r = _robot_status(stub.status, rid)
    return t, r["boots"]


def wait_boot(stub, rid: int, before: int, deadline: float = WALL_DEADLINE) -> tuple[float, float]:
    """Wait for robot `rid`'s boot count to pass `before`; return the sim-time bracket
    (last time seen not booted, first time seen booted) of that boot. Polled, so the bracket
    is wide when the test thread is slow, but the boot always lies inside it."""
    end = time.monotonic() + deadline
    last_old = None
    while True:
        t, n = boots(stub, rid)
        if n > before:
            return (last_old if last_old is not None else float("-inf")), t
        last_old = t
        if time.monotonic() > end:
            raise TimeoutError(f"robot {rid} did not boot within {deadline} s of wall time")
        time.sleep(0.001)


def ask(port: serial.Serial, line: bytes, lines: int = 1) -> list[bytes]:
    port.write(line + b"\r")
    return [port.readline() for _ in range(lines)]


def batch(port: serial.Serial, commands, image_size: int = 3200) -> dict:
    """Send one binary batch (e.g. [("D", 100, 100), "N", "Q"]); return {letter: value} of its
    getters, decoded by mas_protocol.serial (an image is an sp.Image)."""
    port.write(sp.encode_batch(commands))
    n = sp.reply_size(commands, image_size)
    data = port.read(n)
    assert len(data) == n, (len(data), n)
    return dict(sp.decode_bin_reply(data, commands))


def grey_of(img: "sp.Image"):
    a = img.array().astype(float)
    return a if a.ndim == 2 else a[..., 0] * 0.299 + a[..., 1] * 0.587 + a[..., 2] * 0.114


class VrpnProbe:
    """TCP-only VRPN client: keeps the last Pos_Quat per tracker name and a count."""
    HDR = struct.Struct("!iiiiii")

    def __init__(self, host: str, port: int):
        self.sock = socket.create_connection((host, port), timeout=2.0)
        self.sock.sendall(b"vrpn: ver. 07.38  0".ljust(24, b"\0"))
        self.names: dict[int, str] = {}
        self.types: dict[int, str] = {}
        self.last: dict[str, tuple] = {}
        self.count: dict[str, int] = {}
        self.times: dict[str, list[float]] = {}
        self._stop = False
        self._t = threading.Thread(target=self._loop, daemon=True)
        self._t.start()

    def _loop(self):
        buf = b""
        cookie = False
        while not self._stop:
            try:
                data = self.sock.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                return
            if not data:
                return
            buf += data
            if not cookie:
                if len(buf) < 24:
                    continue
                assert buf.startswith(b"vrpn: ver. 07.")
                buf, cookie = buf[24:], True
            while len(buf) >= 24:
                length, sec, usec, sender, mtype, _ = self.HDR.unpack_from(buf)
                total = 24 + ((length - 24 + 7) & ~7)
                if len(buf) < total:
                    break
                payload, buf = buf[24:length], buf[total:]
                if mtype in (-1, -2):
                    n = struct.unpack_from("!i", payload)[0]
                    name = payload[4:4 + n - 1].decode()
                    (self.names if mtype == -1 else self.types)[sender] = name
                elif self.types.get(mtype) == "vrpn_Tracker Pos_Quat":
                    v = struct.unpack_from("!ii3d4d", payload)
                    name = self.names.get(sender, str(sender))
                    self.last[name] = (v[2:5], v[5:9], sec + usec * 1e-6)
                    self.count[name] = self.count.get(name, 0) + 1
                    self.times.setdefault(name, []).append(time.monotonic())

    def wait(self, name: str, n: int = 1, timeout: float = WALL_DEADLINE):
        end = time.monotonic() + timeout
        start = self.count.get(name, 0)
        while self.count.get(name, 0) < start + n:
            if time.monotonic() > end:
                raise TimeoutError(f"no report for {name}")
            time.sleep(0.005)
        return self.last[name]

    def wait_stamp(self, name: str, stamp: float, timeout: float = WALL_DEADLINE):
        """The first report for `name` sampled at or after mission time `stamp` (the VRPN time
        field is the sample's mission time), so nothing sampled earlier is taken for it."""
        end = time.monotonic() + timeout
        while True:
            last = self.last.get(name)
            if last is not None and last[2] >= stamp - 1e-6:
                return last
            if time.monotonic() > end:
                raise TimeoutError(f"no report for {name} stamped at or after {stamp:.3f}")
            time.sleep(0.005)

    def close(self):
        self._stop = True
        self.sock.close()
