"""A native VRPN tracker server (wire format of vrpn_Connection 07.xx) for the HIL stub.

Speaks what a stock vrpn_server speaks: a TCP listener and a UDP socket on one port, the UDP
"lob" datagram answered by a TCP connect back, plain TCP clients, the 24-byte cookie, sender and
type descriptions (also mid-stream), the client's UDP description, and `vrpn_Tracker Pos_Quat`
reports (64-byte big-endian bodies) over TCP or, once the client described a UDP port, over UDP
with several messages per datagram. Like every stock device it answers a client's
`vrpn_Base ping_message` for one of its trackers with a `vrpn_Base pong_message` from that
tracker (vrpn_BaseClass: a client pings when it starts and after a drop, then every second until
a pong arrives; after 3 s it warns "No response from server", after 10 s it reports errors).
"""
from __future__ import annotations

import math
import select
import socket
import struct
import threading
import time
from collections import Counter

MAGIC_PREFIX = b"vrpn: ver. 07."  # peers must agree up to the last '.'; minor may differ
COOKIE_SIZE = 24
HEADER = struct.Struct("!iiiiii")  # length, tv_sec, tv_usec, sender, type, sequence (padding)
POS_QUAT = struct.Struct("!ii3d4d")  # sensor, sensor again (alignment), pos[3] m, quat x,y,z,w
VELOCITY = struct.Struct("!ii3d4dd")  # sensor, pad, vel[3], vel_quat[4], vel_quat_dt
SENDER_DESCRIPTION, TYPE_DESCRIPTION, UDP_DESCRIPTION = -1, -2, -3
UDP_BUFLEN = 1472  # vrpn_CONNECTION_UDP_BUFLEN
# Types a stock tracker server registers, in its order; ids are positions in this list.
PING_NAME, PONG_NAME, TEXT_NAME = "vrpn_Base ping_message", "vrpn_Base pong_message", "vrpn_Base text_message"
TYPE_NAMES = [PING_NAME, PONG_NAME, "vrpn_Tracker Pos_Quat", "vrpn_Tracker Velocity",
              "vrpn_Tracker Acceleration", "vrpn_Tracker To_Room", TEXT_NAME]
CONTROL_SENDER = "VRPN Control"  # the connection's own sender: not a device, never pinged
MAX_NAME = 100  # vrpn_CNAME_LENGTH
TEXT_HEAD = struct.Struct("!II")  # text message: severity (0 normal, 1 warning, 2 error), level


def frame(sender: int, mtype: int, payload: bytes, t: float, seq: int = 0) -> bytes:
    """One framed message: length counts the header and the unpadded payload; the payload is
    zero-padded to a multiple of 8. The time is truncated to the microsecond, never rounded up:
    a report must not carry a time later than the instant it describes."""
    sec = math.floor(t)
    usec = min(math.floor((t - sec) * 1e6), 999_999)
    pad = (-len(payload)) % 8
    return HEADER.pack(COOKIE_SIZE + len(payload), sec, usec, sender, mtype, seq) + payload + b"\0" * pad


def name_payload(name: str) -> bytes:
    raw = name.encode() + b"\0"
    return struct.pack("!i", len(raw)) + raw


def decode_name(payload: bytes) -> str | None:
    """A peer's sender/type description (int32 length with the NUL, then the name), or None
    when malformed."""
    if len(payload) < 5:
        return None
    (n,) = struct.unpack_from("!i", payload)
    if n < 1 or n > MAX_NAME + 1 or 4 + n > len(payload):
        return None
    return payload[4:4 + n].split(b"\0", 1)[0].decode("utf-8", "replace")


class _Client:
    """One connected endpoint. Sends are serialised by a lock (report() runs on the caller's
    thread, descriptions on the server thread)."""

    def __init__(self, sock: socket.socket, peer: tuple, tcp_only: bool):
        self.sock = sock
        self.peer = peer
        self.tcp_only = tcp_only
        self.buf = b""
        self.connected = False  # cookie received and checked
        self.udp_addr: tuple | None = None
        self.senders: dict[int, str] = {}  # the client's own ids -> names (its descriptions)
        self.types: dict[int, str] = {}
        self.lock = threading.Lock()
        self.seq = 0


class VrpnServer:
    """Serves trackers by name. Positions in metres, quaternions (x, y, z, w), times in seconds
    of the server clock: `clock()` (default time.time, epoch as a stock server) stamps reports
    given no time, descriptions and pongs. `version` is the cookie's XX.YY.

    Figures: `pings` counts what clients' pings got ({"answered", "unknown_sender"}: a ping for a
    tracker this server does not serve stays unanswered, as on a stock server); `client_texts`
    counts the text messages clients sent us by severity ({"normal", "warning", "error"}): an
    upstream client sends its "No response from server" warnings to the server too."""

    def __init__(self, host: str = "127.0.0.1", port: int = 3883, version: str = "07.38",
                 send_velocity: bool = False, id_base: int = 0, clock=time.time):
        self.host = host
        self.clock = clock
        self.id_base = id_base  # shifts tracker and type ids, as another server build would
        self._want_port = port
        self.version = version
        self.send_velocity = send_velocity
        self.port = 0
        self.rejected = {"bad_cookie": 0, "bad_lob": 0, "bad_frame": 0, "bad_description": 0,
                         "bad_text": 0}
        self.pings: Counter = Counter()
        self.client_texts: Counter = Counter()
        self.last_client_text: str | None = None
        self._senders: dict[str, int] = {"VRPN Control": 0}
        self._clients: list[_Client] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._tcp: socket.socket | None = None
        self._udp: socket.socket | None = None

    # ---- lifecycle -------------------------------------------------------------------------
    def start(self) -> "VrpnServer":
        for _ in range(20):  # an ephemeral TCP port may be taken on UDP: pick another
            tcp = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            tcp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            tcp.bind((self.host, self._want_port))
            port = tcp.getsockname()[1]
            udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            udp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                udp.bind((self.host, port))
            except OSError:
                tcp.close()
                udp.close()
                if self._want_port:
                    raise
                continue
            break
        else:
            raise OSError("no port free on both TCP and UDP")
        tcp.listen(8)
        self._tcp, self._udp, self.port = tcp, udp, port
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name=f"vrpn-server-{port}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2.0)
            self._thread = None
        with self._lock:
            clients, self._clients = self._clients, []
        for c in clients:
            _close(c.sock)
        for s in (self._tcp, self._udp):
            if s:
                _close(s)
        self._tcp = self._udp = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    @property
    def client_count(self) -> int:
        with self._lock:
            return sum(1 for c in self._clients if c.connected)

    @property
    def udp_client_count(self) -> int:
        """Connected clients that described a UDP port (their reports go over UDP)."""
        with self._lock:
            return sum(1 for c in self._clients if c.connected and c.udp_addr)

    # ---- trackers and reports --------------------------------------------------------------
    def add_tracker(self, name: str) -> int:
        """Registers a tracker (sender); connected clients get its description at once."""
        with self._lock:
            if name in self._senders:
                return self._senders[name]
            sid = len(self._senders) + self.id_base
            self._senders[name] = sid
            clients = [c for c in self._clients if c.connected]
        msg = frame(sid, SENDER_DESCRIPTION, name_payload(name), self.clock())
        for c in clients:
            self._send_tcp(c, msg)
        return sid

    def report(self, name: str, pos, quat, t: float | None = None, sensor: int = 0) -> None:
        self.report_many([(name, pos, quat, t, sensor)])

    def report_many(self, items) -> None:
        """Sends several reports at once, as a server main loop does: UDP clients get them packed
        into as few datagrams as fit in 1472 bytes. items: (name, pos, quat, t|None, sensor)."""
        msgs = []
        for name, pos, quat, t, sensor in items:
            sid = self._senders.get(name)
            if sid is None:
                sid = self.add_tracker(name)
            t = self.clock() if t is None else t
            msgs.append((sid, self.id_base + 2, POS_QUAT.pack(sensor, sensor, *pos, *quat), t))
            if self.send_velocity:
                msgs.append((sid, self.id_base + 3, VELOCITY.pack(sensor, sensor, 0, 0, 0, 0, 0, 0, 1, 0.0), t))
        with self._lock:
            clients = [c for c in self._clients if c.connected]
        for c in clients:
            with c.lock:
                framed = []
                for sid, mtype, payload, t in msgs:
                    c.seq += 1
                    framed.append(frame(sid, mtype, payload, t, c.seq))
            if c.udp_addr is None:
                self._send_tcp(c, b"".join(framed))
            else:
                self._send_udp(c, framed)

    # ---- internals -------------------------------------------------------------------------
    def _send_tcp(self, c: _Client, data: bytes) -> None:
        try:
            with c.lock:
                c.sock.sendall(data)
        except OSError:
            self._drop(c)

    def _send_udp(self, c: _Client, framed: list[bytes]) -> None:
        batch = b""
        try:
            for m in framed:
                if batch and len(batch) + len(m) > UDP_BUFLEN:
                    self._udp.sendto(batch, c.udp_addr)
                    batch = b""
                batch += m
            if batch:
                self._udp.sendto(batch, c.udp_addr)
        except (OSError, AttributeError):
            pass  # UDP is best effort; a vanished client is found by its TCP link

    def _drop(self, c: _Client) -> None:
        with self._lock:
            if c in self._clients:
                self._clients.remove(c)
        _close(c.sock)

    def _cookie(self) -> bytes:
        return f"vrpn: ver. {self.version}  0".encode().ljust(COOKIE_SIZE, b"\0")

    def _add_client(self, sock: socket.socket, peer: tuple, tcp_only: bool) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(2.0)  # a client that stops reading must not wedge report() forever
        c = _Client(sock, peer, tcp_only)
        try:
            sock.sendall(self._cookie())
        except OSError:
            _close(sock)
            return
        with self._lock:
            self._clients.append(c)

    def _serve(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                clients = list(self._clients)
            socks = [self._tcp, self._udp] + [c.sock for c in clients]
            try:
                ready, _, _ = select.select(socks, [], [], 0.05)
            except (OSError, ValueError):
                continue  # a client socket closed under us: rebuild the list
            for s in ready:
                try:
                    if s is self._tcp:
                        sock, peer = self._tcp.accept()
                        self._add_client(sock, peer, tcp_only=True)
                    elif s is self._udp:
                        self._handle_lob(*self._udp.recvfrom(2048))
                    else:
                        c = next(c for c in clients if c.sock is s)
                        self._handle_client_data(c)
                except OSError:
                    continue
                except Exception:  # whatever a client sends, the server keeps serving
                    self.rejected["bad_frame"] += 1

    def _handle_lob(self, data: bytes, addr: tuple) -> None:
        """A lob datagram "<ip> <port>\\0": connect back to the client's TCP listener on the
        datagram's source address (the IP in the text is ignored, as stock VRPN does)."""
        try:
            _ip, port_text = data.split(b"\0", 1)[0].decode("ascii").split()
            port = int(port_text)
        except (UnicodeDecodeError, ValueError):
            self.rejected["bad_lob"] += 1
            return
        if port < 1024 or port > 65535:
            self.rejected["bad_lob"] += 1
            return
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.settimeout(1.0)
        try:
            sock.connect((addr[0], port))
        except OSError:
            _close(sock)
            return
        sock.settimeout(None)
        self._add_client(sock, (addr[0], port), tcp_only=False)

    def _handle_client_data(self, c: _Client) -> None:
        try:
            data = c.sock.recv(65536)
        except OSError:
            data = b""
        if not data:
            self._drop(c)
            return
        c.buf += data
        if not c.connected:
            if len(c.buf) < COOKIE_SIZE:
                return
            cookie, c.buf = c.buf[:COOKIE_SIZE], c.buf[COOKIE_SIZE:]
            mode = cookie[len(MAGIC_PREFIX) + 4:len(MAGIC_PREFIX) + 5]
            if not cookie.startswith(MAGIC_PREFIX) or mode not in (b"0", b"1", b"2", b"3"):
                self.rejected["bad_cookie"] += 1
                self._drop(c)
                return
            c.connected = True
            self._send_descriptions(c)
        while len(c.buf) >= HEADER.size:
            length, _s, _u, sender, mtype, _q = HEADER.unpack_from(c.buf)
            if length < HEADER.size or length > 64000:
                self.rejected["bad_frame"] += 1
                self._drop(c)
                return
            total = HEADER.size + ((length - HEADER.size + 7) & ~7)
            if len(c.buf) < total:
                return
            payload, c.buf = c.buf[HEADER.size:length], c.buf[total:]
            if mtype == UDP_DESCRIPTION:
                ip = payload.split(b"\0", 1)[0].decode("ascii", "replace") or c.peer[0]
                if 0 < sender < 65536:
                    c.udp_addr = (ip, sender)
            elif mtype in (SENDER_DESCRIPTION, TYPE_DESCRIPTION):
                name = decode_name(payload)
                if name is None:
                    self.rejected["bad_description"] += 1
                else:
                    (c.senders if mtype == SENDER_DESCRIPTION else c.types)[sender] = name
            elif mtype >= 0:
                self._client_message(c, sender, mtype, payload)

    def _client_message(self, c: _Client, sender: int, mtype: int, payload: bytes) -> None:
        """A user message from a client, named through the client's own descriptions."""
        kind = c.types.get(mtype)
        if kind == PING_NAME:
            name = c.senders.get(sender)
            with self._lock:
                sid = self._senders.get(name) if name != CONTROL_SENDER else None
            if sid is None:
                self.pings["unknown_sender"] += 1
                return
            self.pings["answered"] += 1
            with c.lock:
                c.seq += 1
                pong = frame(sid, self.id_base + TYPE_NAMES.index(PONG_NAME), b"", self.clock(), c.seq)
            self._send_tcp(c, pong)  # reliable class of service: always TCP
        elif kind == TEXT_NAME:
            if len(payload) < TEXT_HEAD.size + 1:
                self.rejected["bad_text"] += 1
                return
            severity, _level = TEXT_HEAD.unpack_from(payload)
            text = payload[TEXT_HEAD.size:].split(b"\0", 1)[0].decode("utf-8", "replace")
            self.client_texts[{0: "normal", 1: "warning", 2: "error"}.get(severity, "other")] += 1
            self.last_client_text = text

    def _send_descriptions(self, c: _Client) -> None:
        now = self.clock()
        msgs = []
        if not c.tcp_only:
            msgs.append(frame(self.port, UDP_DESCRIPTION, self.host.encode() + b"\0", now))
        with self._lock:
            senders = sorted(self._senders.items(), key=lambda kv: kv[1])
        msgs += [frame(sid, SENDER_DESCRIPTION, name_payload(n), now) for n, sid in senders]
        msgs += [frame(self.id_base + i, TYPE_DESCRIPTION, name_payload(n), now)
                 for i, n in enumerate(TYPE_NAMES)]
        self._send_tcp(c, b"".join(msgs))


def _close(s: socket.socket) -> None:
    try:
        s.close()
    except OSError:
        pass
