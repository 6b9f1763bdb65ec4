"""Native VRPN tracker client (no C++ library): one connection per server carrying any number
of trackers, TCP-only or UDP ("lob" + TCP callback, data over UDP), names resolved from the
server's descriptions, automatic reconnect with the id tables cleared."""
from __future__ import annotations

import collections
import logging
import select
import socket
import time

from . import vrpn_wire as w
from .base import RawPose, Source

log = logging.getLogger("tracking_bridge.vrpn")
TRANSPORTS = ("tcp", "udp")


class VrpnSource(Source):
    """Trackers `names` (None = every tracker the server describes) from host:port.

    transport "tcp": plain TCP connect, everything arrives on TCP (works through NAT).
    transport "udp": the stock client's way: a UDP lob datagram makes the server connect back to
    our TCP listener; we then describe a UDP port and low-latency reports arrive there.
    Reports whose sender or type id is not described yet wait (at most `pending_max`, for at
    most `pending_age` s) and are dropped and counted ("undescribed") after that.
    """

    def __init__(self, url: str, rejects, host: str, port: int = 3883, names=None,
                 transport: str = "tcp", retry: float = 1.0, pending_max: int = 256,
                 pending_age: float = 1.0, lob_interval: float = 2.0):
        super().__init__(url, rejects)
        if transport not in TRANSPORTS:
            raise ValueError(f"vrpn transport must be one of {TRANSPORTS}, got {transport!r}")
        self.host, self.port, self.transport = host, port, transport
        self.names = set(names) if names else None
        self.retry = retry
        self.pending_max, self.pending_age = pending_max, pending_age
        self.lob_interval = lob_interval  # s between lob datagrams (stock client: 2 s)
        self.server_version = ""
        self.superseded = 0  # reports replaced by a newer one of the same body in one read
        self._failure_logged = -1e9
        self._reset_tables()

    def _reset_tables(self) -> None:
        # Ids are per connection: a restarted server may number its senders and types anew.
        for _ in getattr(self, "_pending", ()):
            self.rejects.reject("undescribed", "connection lost before the description came")
        self.senders: dict[int, str] = {}
        self.types: dict[int, str] = {}
        self._wanted: dict[int, str] = {}  # described sender ids of trackers we deliver
        self._pq_type: int | None = None   # the type id described as Pos_Quat
        self._pending: collections.deque = collections.deque()
        self._batch: dict[str, RawPose] = {}  # newest report per body from the current read

    # ---- connection loop -------------------------------------------------------------------
    def run(self) -> None:
        while not self._stop.is_set():
            try:
                self._session()
            except w.WireError as e:
                self.rejects.reject(e.reason, f"{self.host}:{self.port}: {e.detail}")
            except OSError as e:
                if self._stop.is_set():
                    pass
                elif self.connected.is_set():
                    log.warning("VRPN %s:%d lost: %s; reconnecting", self.host, self.port, e)
                elif time.monotonic() - self._failure_logged > 30.0:
                    self._failure_logged = time.monotonic()
                    log.warning("VRPN %s:%d: cannot connect (%s); retrying every %.1f s",
                                self.host, self.port, e, self.retry)
            finally:
                if self.connected.is_set() and not self._stop.is_set():
                    log.info("VRPN %s:%d disconnected", self.host, self.port)
                self.connected.clear()
                self._close_all()
                self._reset_tables()
            self._stop.wait(self.retry)

    def _session(self) -> None:
        udp = None
        if self.transport == "tcp":
            tcp = socket.create_connection((self.host, self.port), timeout=2.0)
            self._socks.append(tcp)
        else:
            tcp, udp = self._lob_connect()
            if tcp is None:
                return
        tcp.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        tcp.sendall(w.make_cookie())
        cookie = _recv_exact(tcp, w.COOKIE_SIZE, 2.0)
        self.server_version = w.check_cookie(cookie)
        if self.server_version != w.OUR_VERSION and self.connects == 0:
            log.info("VRPN server version %s (ours %s): minor versions differ, not a problem",
                     self.server_version, w.OUR_VERSION)
        if udp is not None:
            ip, port = udp.getsockname()
            tcp.sendall(w.frame(port, w.UDP_DESCRIPTION, ip.encode() + b"\0", time.time()))
        tcp.settimeout(None)
        self.connects += 1
        self.connected.set()
        log.info("VRPN connected to %s:%d (server %s, %s)", self.host, self.port,
                 self.server_version, self.transport)
        self._stream(tcp, udp)

    def _lob_connect(self):
        """UDP lob "<ip> <port>\\0" to the server, re-sent every lob_interval, until it connects
        back to our TCP listener."""
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socks.append(probe)
        probe.connect((self.host, self.port))
        local_ip = probe.getsockname()[0]
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._socks.append(listener)
        listener.bind((local_ip, 0))
        listener.listen(1)
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socks.append(udp)
        udp.bind((local_ip, 0))
        udp.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        lob = f"{local_ip} {listener.getsockname()[1]}".encode() + b"\0"
        deadline = 0.0
        while not self._stop.is_set():
            if time.monotonic() >= deadline:
                try:
                    probe.send(lob)
                except OSError:
                    pass  # server not up yet (ICMP refused): keep lobbing
                deadline = time.monotonic() + self.lob_interval
            ready, _, _ = select.select([listener], [], [], 0.1)
            if ready:
                tcp, _ = listener.accept()
                listener.close()  # a second call-back (answering an earlier lob) is refused
                self._socks.append(tcp)
                tcp.settimeout(2.0)
                return tcp, udp
        return None, None

    def _stream(self, tcp: socket.socket, udp: socket.socket | None) -> None:
        buf = bytearray()
        watch = [tcp] + ([udp] if udp is not None else [])
        while not self._stop.is_set():
            ready, _, _ = select.select(watch, [], [], 0.1)
            for s in ready:
                if s is tcp:
                    data = tcp.recv(65536)
                    now = time.monotonic()
                    if not data:
                        raise ConnectionResetError("server closed the connection")
                    buf += data
                    try:
                        msgs, used = w.scan_messages(buf)
                    except w.WireError as e:  # cannot be framed any more: reconnect
                        self._messages(buf, e.framed, now)
                        self._flush()  # what came before the bad header is delivered
                        raise
                    self._messages(buf, msgs, now)
                    del buf[:used]
                else:
                    for _ in range(256):  # drain what is queued, then publish the newest
                        try:
                            data = udp.recv(65536, socket.MSG_DONTWAIT)
                        except BlockingIOError:
                            break
                        self._datagram(data, time.monotonic())
            self._flush()
            self._expire_pending(time.monotonic())

    def _datagram(self, data: bytes, now: float) -> None:
        """Several framed messages per datagram; garbage or a truncated tail drops the rest of
        that datagram only."""
        try:
            msgs, used = w.scan_messages(data)
        except w.WireError as e:
            self.rejects.reject(e.reason, "UDP datagram")
            msgs, used = e.framed, len(data)
        if used != len(data):
            self.rejects.reject("truncated", f"{len(data) - used} stray bytes in a UDP datagram")
        self._messages(data, msgs, now)

    # ---- messages --------------------------------------------------------------------------
    def _messages(self, buf, msgs: list, now: float) -> None:
        """Framed messages (scan_messages) of buf. A report of a described tracker we deliver
        takes the short way; everything else (descriptions, undescribed ids, other types)
        goes through _handle with its payload copied."""
        wanted = self._wanted
        for sender, mtype, t, off, n in msgs:
            name = wanted.get(sender) if mtype == self._pq_type else None
            if name is not None:
                self._report(name, buf, off, n, t, now)
            else:
                self._handle(sender, mtype, t, bytes(buf[off:off + n]), now)

    def _handle(self, sender: int, mtype: int, t: float, payload: bytes, now: float) -> None:
        if mtype < 0:
            if mtype in (w.SENDER_DESCRIPTION, w.TYPE_DESCRIPTION):
                try:
                    name = w.decode_name(payload)
                except w.WireError as e:
                    self.rejects.reject(e.reason, f"description of id {sender}")
                    return
                self._describe(mtype, sender, name)
                if self._pending:
                    self._retry_pending(now)
            return  # UDP/log descriptions and other system messages need no action here
        if sender not in self.senders or mtype not in self.types:
            self._pending.append((sender, mtype, t, payload, now))
            if len(self._pending) > self.pending_max:
                self._pending.popleft()
                self.rejects.reject("undescribed", "report before its sender/type description")
            return
        if self.types[mtype] != w.POS_QUAT_NAME:
            return  # velocity, acceleration, pings: not used
        name = self._wanted.get(sender)
        if name is not None:
            self._report(name, payload, 0, len(payload), t, now)

    def _describe(self, mtype: int, ident: int, name: str) -> None:
        """A sender or type description: (re)names the id; keeps the short-way tables."""
        if mtype == w.SENDER_DESCRIPTION:
            self.senders[ident] = name
            if name != w.CONTROL_SENDER and (self.names is None or name in self.names):
                self._wanted[ident] = name
            else:
                self._wanted.pop(ident, None)
        else:
            self.types[ident] = name
            if name == w.POS_QUAT_NAME:
                self._pq_type = ident
            elif self._pq_type == ident:
                self._pq_type = None

    def _report(self, name: str, buf, off: int, n: int, t: float, now: float) -> None:
        """A Pos_Quat report of tracker `name`: the newest per body of this read is kept."""
        try:
            sensor, pos, quat = w.decode_pos_quat(buf, off, n)
        except w.WireError as e:
            self.rejects.reject(e.reason, f"tracker {name!r}")
            return
        if sensor:
            name = f"{name}/{sensor}"
        if name in self._batch:
            self.superseded += 1
        self._batch[name] = RawPose(name, None, pos, quat, True, t, now)

    def _flush(self) -> None:
        """Delivers what one read brought, one (the newest) report per body: when the bridge
        falls behind, a backlog of old poses is skipped instead of adding latency."""
        if self._batch:
            batch, self._batch = self._batch, {}
            self._sink(list(batch.values()))

    def _retry_pending(self, now: float) -> None:
        waiting, self._pending = self._pending, collections.deque()
        for sender, mtype, t, payload, recv in waiting:
            self._handle(sender, mtype, t, payload, recv)

    def _expire_pending(self, now: float) -> None:
        while self._pending and now - self._pending[0][4] > self.pending_age:
            self._pending.popleft()
            self.rejects.reject("undescribed", "no description arrived for a report")


def _recv_exact(sock: socket.socket, n: int, timeout: float) -> bytes:
    sock.settimeout(timeout)
    out = b""
    while len(out) < n:
        chunk = sock.recv(n - len(out))
        if not chunk:
            raise ConnectionResetError("closed during the cookie exchange")
        out += chunk
    return out
