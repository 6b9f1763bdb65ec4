"""A VRPN client that behaves like upstream's C++ remotes (vrpn_BaseClassUnique::client_mainloop),
for testing servers the way `vrpn_print_devices` uses them.

Each remote object pings its device when its first mainloop runs and again after a dropped
connection; while no pong has come it pings once a second, and on each of those pings it warns
"No response from server for >= 3 seconds" from 3 s on and reports the error "... >= 10
seconds" from 10 s on (sent as text messages on the connection, as upstream does). A pong from
the device's sender ends the cycle for every object of that device. vrpn_print_devices opens
five objects per device (tracker, button, analog, dial, text receiver), so a silent server gets
five warnings a second. Times are the wall clock (gettimeofday), as upstream. Like upstream's
mainloop, each mainloop first reads everything that has arrived and only then checks its
timers, so a client thread that was starved never mistakes its own delay for a silent server.
"""
from __future__ import annotations

import socket
import struct
import time
from collections import Counter

COOKIE = b"vrpn: ver. 07.38  0".ljust(24, b"\0")
HEADER = struct.Struct("!iiiiii")
PING, PONG, TEXT = "vrpn_Base ping_message", "vrpn_Base pong_message", "vrpn_Base text_message"
POS_QUAT = "vrpn_Tracker Pos_Quat"
WARNING, ERROR = 1, 2        # vrpn_TEXT_SEVERITY
MAX_TEXT = 1024              # vrpn_MAX_TEXT_LEN


def frame(sender: int, mtype: int, payload: bytes, t: float) -> bytes:
    sec = int(t)
    return (HEADER.pack(24 + len(payload), sec, int((t - sec) * 1e6), sender, mtype, 0)
            + payload + b"\0" * ((-len(payload)) % 8))


def describe(ident: int, kind: int, name: str) -> bytes:
    raw = name.encode() + b"\0"
    return frame(ident, kind, struct.pack("!i", len(raw)) + raw, time.time())


class Remote:
    """One remote object's ping state (d_unanswered_ping, d_time_first_ping, d_time_last_warned)."""

    def __init__(self, device: str):
        self.device = device
        self.first_mainloop = True
        self.unanswered = False
        self.first_ping = 0.0
        self.last_warned = 0.0
        self.flatline = False


class UpstreamClient:
    """Connects like upstream: transport "udp" (the default name form `Tracker0@host`: a UDP
    "lob" datagram asks the server to connect back to our TCP listener, re-sent every 2 s until
    it does; we then describe a UDP port and reports arrive there, pongs still over TCP) or
    "tcp" (`tcp://host:port`). Describes its senders and types (its own ids, in an order unlike
    the server's), and runs `objects` remotes per device. `recheck` (s) makes every object start
    a new ping cycle that long after its last pong, so a long run keeps sampling the server
    rather than pinging only at start (upstream pings only at start and after drops). Figures
    per device: warnings, errors, pongs (Counters), pong_waits (s, ping cycle start -> pong);
    reports [(name, message time, receive time)], the receive time read from `now` (default the
    wall clock; pass the mission clock's now in a scaled run)."""

    def __init__(self, host: str, port: int, devices: list[str], objects: int = 5,
                 recheck: float | None = None, now=time.time, transport: str = "tcp"):
        if transport not in ("tcp", "udp"):
            raise ValueError(f"transport must be tcp or udp, got {transport!r}")
        self.now = now
        self.udp: socket.socket | None = None
        self.sock = self._connect_back(host, port) if transport == "udp" else \
            socket.create_connection((host, port), timeout=5.0)
        self.devices = devices
        self.recheck = recheck
        # our ids: 0 "VRPN Control", then the devices; types in our own order
        self.my_sender = {name: i + 1 for i, name in enumerate(devices)}
        self.my_type = {TEXT: 0, POS_QUAT: 1, PONG: 2, PING: 3}
        self.remotes = [Remote(d) for d in devices for _ in range(objects)]
        self.peer_senders: dict[int, str] = {}
        self.peer_types: dict[int, str] = {}
        self.warnings, self.errors, self.pongs = Counter(), Counter(), Counter()
        self.pong_waits: list[float] = []
        self.reports: list[tuple[str, float, float]] = []
        self._last_pong: dict[str, float] = {}
        self._buf = b""
        self._cookie_ok = False
        out = COOKIE
        if transport == "udp":
            self.udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.udp.bind(("127.0.0.1", 0))
            self.udp.setblocking(False)
            out += frame(self.udp.getsockname()[1], -3, b"127.0.0.1\0", time.time())
        out += describe(0, -1, "VRPN Control")
        out += b"".join(describe(i, -1, n) for n, i in self.my_sender.items())
        out += b"".join(describe(i, -2, n) for n, i in self.my_type.items())
        self.sock.sendall(out)
        self.sock.setblocking(False)

    @staticmethod
    def _connect_back(host: str, port: int) -> socket.socket:
        listener = socket.create_server(("127.0.0.1", 0))
        lob = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            listener.settimeout(2.0)
            for _ in range(5):
                lob.sendto(f"127.0.0.1 {listener.getsockname()[1]}".encode() + b"\0", (host, port))
                try:
                    sock, _peer = listener.accept()
                    sock.settimeout(5.0)
                    return sock
                except socket.timeout:
                    continue
            raise ConnectionError("the server never connected back")
        finally:
            lob.close()
            listener.close()

    @property
    def socks(self) -> list[socket.socket]:
        return [self.sock] + ([self.udp] if self.udp else [])

    def close(self) -> None:
        for sk in self.socks:
            sk.close()

    def _send(self, data: bytes) -> None:
        self.sock.setblocking(True)
        try:
            self.sock.sendall(data)
        finally:
            self.sock.setblocking(False)

    def _ping(self, r: Remote, now: float) -> None:
        self._send(frame(self.my_sender[r.device], self.my_type[PING], b"", now))

    def _text(self, r: Remote, severity: int, level: int, text: str, now: float) -> None:
        body = struct.pack("!II", severity, level) + text.encode() + b"\0"
        self._send(frame(self.my_sender[r.device], self.my_type[TEXT], body.ljust(8 + MAX_TEXT, b"\0"), now))

    # ---- the connection's mainloop: read and dispatch what arrived ---------------------------
    def _read(self) -> None:
        while True:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            if not data:
                raise ConnectionError("server closed the connection")
            self._buf += data
        datagrams = []
        while self.udp is not None:
            try:
                datagrams.append(self.udp.recv(65536))
            except (BlockingIOError, InterruptedError):
                break
        recv = self.now()   # after the reads: every message in them arrived before this
        if not self._cookie_ok:
            if len(self._buf) < 24:
                return
            assert self._buf.startswith(b"vrpn: ver. 07."), self._buf[:24]
            self._buf, self._cookie_ok = self._buf[24:], True
        self._buf = self._messages(self._buf, recv)
        for d in datagrams:            # several framed messages per datagram
            self._messages(d, recv)

    def _messages(self, buf: bytes, recv: float) -> bytes:
        """Handles the complete messages in buf; returns the incomplete rest."""
        while len(buf) >= 24:
            length, sec, usec, sender, mtype, _ = HEADER.unpack_from(buf)
            total = 24 + ((length - 24 + 7) & ~7)
            if len(buf) < total:
                break
            payload, buf = buf[24:length], buf[total:]
            if mtype in (-1, -2):
                (n,) = struct.unpack_from("!i", payload)
                (self.peer_senders if mtype == -1 else self.peer_types)[sender] = payload[4:4 + n - 1].decode()
            elif mtype >= 0:
                self._dispatch(self.peer_senders.get(sender), self.peer_types.get(mtype),
                               sec + usec * 1e-6, recv)
        return buf

    def _dispatch(self, sender: str | None, kind: str | None, t: float, recv: float) -> None:
        if kind == PONG:
            self.pongs[sender] += 1
            now = time.time()
            for r in self.remotes:   # handle_pong is registered for (pong type, device sender)
                if r.device == sender and r.unanswered:
                    r.unanswered = False
                    r.flatline = False
                    self.pong_waits.append(now - r.first_ping)
                    self._last_pong[sender] = now
        elif kind == POS_QUAT:
            self.reports.append((sender, t, recv))

    # ---- each remote's client_mainloop ------------------------------------------------------
    def mainloop(self) -> None:
        self._read()
        now = time.time()
        for r in self.remotes:
            if r.first_mainloop or (self.recheck is not None and not r.unanswered
                                    and now - self._last_pong.get(r.device, now) >= self.recheck):
                r.first_mainloop = False
                r.first_ping, r.last_warned, r.unanswered = now, 0.0, True   # initiate_ping_cycle
                self._ping(r, now)
            if r.unanswered and now - r.last_warned >= 1.0:
                self._ping(r, now)
                r.last_warned = now
                waited = int(now - r.first_ping)
                if waited >= 10:
                    self.errors[r.device] += 1
                    r.flatline = True
                    self._text(r, ERROR, waited, "No response from server for >= 10 seconds", now)
                elif waited >= 3:
                    self.warnings[r.device] += 1
                    self._text(r, WARNING, waited, "No response from server for >= 3 seconds", now)

