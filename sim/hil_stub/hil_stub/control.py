"""Run-time control channel: a Unix stream socket (<run_dir>/control.sock) taking one text
command per line and answering one JSON object per line ({"ok": true, ...} or
{"ok": false, "error": "..."}). Commands (robot = id):

  status                                  world and per-robot state
  fault <robot> key=value ...             corrupt_rate, drop_rate, latency_ms, direction, frozen
  freeze <robot> | thaw <robot>           the robot stops / resumes responding
  hangup <robot> [seconds|never]          pty closes, reappears after seconds (default 1 sim s)
  reconnect <robot>                       reopen a hung-up pty now
  dropout <robot> <seconds>               the mocap body is not tracked for that long (sim s)
  mocap_rate <hz>                         change the mocap rate (sim Hz)
  ir_stuck <robot> <sensor> <value|off>   IR sensor 0..7 reads value (0..4095) whatever it faces
  camera <robot> dead|ok                  a dead camera delivers black frames
  teleport <robot> <x cm> <z cm> <heading deg>
  power <robot>                           power-cycle: bootloader window, then the firmware
  flash <robot>                           rows written through the bootloader emulation
"""
from __future__ import annotations

import json
import math
import os
import socket
import threading
from pathlib import Path


class ControlServer:
    def __init__(self, stub, path: Path):
        self.stub = stub
        self.path = Path(path)
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.rejected = 0

    def start(self) -> "ControlServer":
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.bind(str(self.path))
        s.listen(4)
        s.settimeout(0.2)
        self._sock = s
        self._thread = threading.Thread(target=self._serve, name="hil-control", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2.0)
        if self._sock:
            self._sock.close()
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except (TimeoutError, socket.timeout):
                continue
            except OSError:
                return
            threading.Thread(target=self._client, args=(conn,), daemon=True).start()

    def _client(self, conn: socket.socket) -> None:
        with conn:
            f = conn.makefile("rwb")
            for raw in f:
                if len(raw) > 4096:
                    reply = {"ok": False, "error": "line too long"}
                else:
                    reply = self.handle(raw.decode("utf-8", "replace"))
                try:
                    f.write((json.dumps(reply) + "\n").encode())
                    f.flush()
                except OSError:
                    return

    def handle(self, line: str) -> dict:
        """Execute one command line; never raises."""
        words = line.split()
        if not words:
            return {"ok": False, "error": "empty command"}
        cmd, args = words[0].lower(), words[1:]
        st = self.stub
        try:
            if cmd == "status":
                return {"ok": True, **st.status()}
            if cmd == "mocap_rate":
                st.mocap.set_rate(float(args[0]))
                return {"ok": True}
            rid = int(args[0])
            if cmd == "fault":
                kv = {}
                for a in args[1:]:
                    k, _, v = a.partition("=")
                    if not _:
                        raise ValueError(f"expected key=value, got {a!r}")
                    kv[k] = v
                return {"ok": True, "faults": st.set_faults(rid, **kv)}
            if cmd in ("freeze", "thaw"):
                st.freeze(rid, cmd == "freeze")
                return {"ok": True}
            if cmd == "hangup":
                dur = 1.0 if len(args) < 2 else (None if args[1] == "never" else float(args[1]))
                st.hang_up(rid, dur)
                return {"ok": True}
            if cmd == "reconnect":
                return {"ok": True, "device": st.reconnect(rid)}
            if cmd == "dropout":
                st.mocap_dropout(rid, float(args[1]))
                return {"ok": True}
            if cmd == "ir_stuck":
                st.stick_ir(rid, int(args[1]), None if args[2] == "off" else int(args[2]))
                return {"ok": True}
            if cmd == "camera":
                if args[1] not in ("dead", "ok"):
                    raise ValueError("camera: dead or ok")
                st.kill_camera(rid, args[1] == "dead")
                return {"ok": True}
            if cmd == "teleport":
                x, z, h = (float(a) for a in args[1:4])
                st.teleport(rid, x, z, math.radians(h))
                return {"ok": True}
            if cmd == "power":
                st.power_cycle(rid)
                return {"ok": True}
            if cmd == "flash":
                return {"ok": True, **st.flash_log(rid)}
            raise ValueError(f"unknown command {cmd!r}")
        except (ValueError, KeyError, IndexError) as e:
            self.rejected += 1
            return {"ok": False, "error": str(e) if not isinstance(e, IndexError) else "missing argument"}


def send_command(path: str | Path, line: str, timeout: float = 5.0) -> dict:
    """Client helper: one command, one reply."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout)
        s.connect(str(path))
        s.sendall(line.strip().encode() + b"\n")
        buf = b""
        while not buf.endswith(b"\n"):
            chunk = s.recv(65536)
            if not chunk:
                break
            buf += chunk
    return json.loads(buf)
