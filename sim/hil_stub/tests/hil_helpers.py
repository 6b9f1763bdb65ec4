"""Client-side helpers for the HIL stub tests: a serial port on a robot's pty driven with the
team's serial codec (mas_protocol.serial), and a minimal VRPN TCP client (cookie, sender
descriptions, Pos_Quat). Named uniquely because pytest runs in importlib mode."""
from __future__ import annotations

import socket
import struct
import threading
import time

import serial
from mas_protocol import serial as sp

BANNER = sp.BANNER


def open_robot(stub, rid: int = 1, timeout: float = 2.0, banner: bool = True) -> serial.Serial:
    """Open the robot's stable symlink with pyserial. With banner=True, power-cycle the robot
    and wait for its boot banner (pyserial flushes input on open, so an earlier banner is gone)."""
    port = serial.Serial(str(stub.robot(rid).pty.link_path), 115200, timeout=timeout)
    if banner:
        stub.power_cycle(rid)
        got = port.read_until(BANNER)
        assert got.endswith(BANNER), got
    return port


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

    def wait(self, name: str, n: int = 1, timeout: float = 5.0):
        end = time.monotonic() + timeout
        start = self.count.get(name, 0)
        while self.count.get(name, 0) < start + n:
            if time.monotonic() > end:
                raise TimeoutError(f"no report for {name}")
            time.sleep(0.005)
        return self.last[name]

    def close(self):
        self._stop = True
        self.sock.close()
