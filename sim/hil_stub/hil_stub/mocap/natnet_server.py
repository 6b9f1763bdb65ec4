"""A NatNet 3.x / 4.x server (OptiTrack Motive's streaming protocol) for the HIL stub.

Command socket: NAT_CONNECT -> NAT_SERVERINFO, NAT_REQUEST_MODELDEF -> NAT_MODELDEF (rigid-body
names and streaming ids), NAT_KEEPALIVE keeps a unicast client subscribed. Frames of data go to
the multicast group (loopback interface) and/or to each live unicast client's command address.
All packets are little-endian `uint16 message id, uint16 byte count, payload`.

Time, as Motive sends it: every time field counts from the server's start on the server's clock
(`clock`, seconds; default time.monotonic). A frame's `fTimestamp` is the seconds since start of
the moment the frame describes; the hi-res ticks (CLOCK_HZ per second, announced in
NAT_SERVERINFO) are CameraMidExposure (that moment), CameraDataReceived and Transmit (when the
frame left), so Transmit - CameraMidExposure is the latency inside the mocap system (NatNet SDK
"latency measurements"). NAT_ECHORESPONSE answers with the server's ticks at reply time.
"""
from __future__ import annotations

import math
import socket
import struct
import threading
import time

NAT_CONNECT, NAT_SERVERINFO, NAT_REQUEST, NAT_RESPONSE = 0, 1, 2, 3
NAT_REQUEST_MODELDEF, NAT_MODELDEF, NAT_FRAMEOFDATA = 4, 5, 7
NAT_KEEPALIVE, NAT_ECHOREQUEST, NAT_ECHORESPONSE, NAT_UNRECOGNIZED_REQUEST = 10, 12, 13, 100
DEFAULT_GROUP = "239.255.42.99"
CLOCK_HZ = 10_000_000  # high-resolution tick frequency announced in NAT_SERVERINFO
CAMERA_TO_HOST_S = 0.0002  # CameraMidExposure -> CameraDataReceived (capped by Transmit)
PROCESSING_S = 0.0004      # default CameraMidExposure -> Transmit when the caller gives no send time
MARKERS_PER_BODY = 3   # markers emitted around each body, so parsers must skip real sections
RIGID_BODY = struct.Struct("<i3f4ffh")  # id, pos m, quat x,y,z,w, mean error m, params (bit0 valid)
LABELED_MARKER = struct.Struct("<i3ffhf")  # id, pos, size, params, residual (3.0+)


def packet(msg_id: int, payload: bytes) -> bytes:
    return struct.pack("<HH", msg_id, len(payload)) + payload


def _cstr(s: str) -> bytes:
    return s.encode() + b"\0"


class NatNetServer:
    """Streams rigid bodies as Motive does. version: NatNet bitstream (major, minor) in 3.0..4.x;
    multicast_group None = unicast only. Positions metres, quaternions (x, y, z, w)."""

    def __init__(self, host: str = "127.0.0.1", command_port: int = 1510, data_port: int = 1511,
                 version: tuple[int, int] = (4, 1), multicast_group: str | None = DEFAULT_GROUP,
                 client_timeout: float = 5.0, app_version: tuple[int, int, int, int] = (3, 1, 0, 0),
                 clock=time.monotonic):
        if not (3, 0) <= tuple(version[:2]) < (5, 0):
            raise ValueError(f"NatNet version {version} not served (3.x and 4.x only)")
        self.host = host
        self.version = (int(version[0]), int(version[1]))
        self.multicast_group = multicast_group
        self.client_timeout = client_timeout
        self.app_version = app_version
        self._want_command_port = command_port
        self.data_port = data_port
        self.command_port = 0
        self.rejected = 0
        self.keepalives = 0
        self.modeldef_requests = 0
        self._bodies: list[tuple[int, str]] = []
        self._clients: dict[tuple, float] = {}  # unicast address -> last time heard
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._cmd: socket.socket | None = None
        self._out: socket.socket | None = None
        self._clock = clock
        self._t0 = clock()

    # ---- lifecycle -------------------------------------------------------------------------
    def start(self) -> "NatNetServer":
        self._t0 = self._clock()  # the server's time counts from here
        cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        cmd.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        cmd.bind((self.host, self._want_command_port))
        cmd.settimeout(0.05)
        self._cmd, self.command_port = cmd, cmd.getsockname()[1]
        if self.data_port == 0:  # pick a free data port for the multicast stream
            probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            probe.bind((self.host, 0))
            self.data_port = probe.getsockname()[1]
            probe.close()
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        out.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(self.host))
        out.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        out.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
        self._out = out
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name="natnet-server", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2.0)
            self._thread = None
        for s in (self._cmd, self._out):
            if s:
                s.close()
        self._cmd = self._out = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def uptime(self) -> float:
        """Seconds since the server started, on its clock."""
        return self._clock() - self._t0

    def set_clock(self, clock) -> None:
        """Moves the server onto another clock (e.g. the mission clock) without a jump in
        uptime at this instant."""
        up = self.uptime()
        self._clock = clock
        self._t0 = clock() - up

    @property
    def clients(self) -> list[tuple]:
        """Unicast clients currently subscribed (heard from within client_timeout)."""
        self._expire()
        with self._lock:
            return list(self._clients)

    # ---- content ---------------------------------------------------------------------------
    def set_bodies(self, bodies) -> None:
        """The rigid-body models: [(streaming id, name)]. Announce the change to clients with
        send_frame(..., models_changed=True)."""
        with self._lock:
            self._bodies = [(int(i), str(n)) for i, n in bodies]

    def send_frame(self, frame_no: int, bodies=(), models_changed: bool = False,
                   timestamp: float | None = None, transmit: float | None = None) -> int:
        """bodies: [(id, (x, y, z), (qx, qy, qz, qw), valid)]. timestamp: seconds since the
        server started of the moment the frame describes (default: now); transmit: seconds since
        start when it is sent (default: timestamp + PROCESSING_S, never before timestamp).
        Returns the datagrams sent."""
        ts = self.uptime() if timestamp is None else timestamp
        tx = ts + PROCESSING_S if transmit is None else max(transmit, ts)
        data = packet(NAT_FRAMEOFDATA, self._frame_payload(frame_no, list(bodies), models_changed, ts, tx))
        sent = 0
        if self.multicast_group:
            try:
                self._out.sendto(data, (self.multicast_group, self.data_port))
                sent += 1
            except OSError:
                pass
        for addr in ([] if self.multicast_group else self.clients):  # Motive: one mode or the other
            try:
                self._cmd.sendto(data, addr)
                sent += 1
            except OSError:
                pass
        return sent

    # ---- packing ---------------------------------------------------------------------------
    def _v41(self) -> bool:
        return self.version >= (4, 1)

    def _section(self, count: int, body: bytes) -> bytes:
        """A data section: count, then (4.1+) the byte count of what follows."""
        return struct.pack("<i", count) + (struct.pack("<i", len(body)) if self._v41() else b"") + body

    def _frame_payload(self, frame_no: int, bodies, models_changed: bool, ts: float,
                       tx: float | None = None) -> bytes:
        names = dict(self._bodies)
        msets, rbs, labeled = b"", b"", b""
        for bid, pos, quat, valid in bodies:
            markers = [(pos[0] + 0.01 * k, pos[1], pos[2]) for k in range(MARKERS_PER_BODY)]
            msets += _cstr(names.get(bid, f"Body{bid}")) + struct.pack("<i", len(markers))
            msets += b"".join(struct.pack("<3f", *m) for m in markers)
            rbs += RIGID_BODY.pack(bid, *pos, *quat, 0.0002, 1 if valid else 0)
            labeled += b"".join(LABELED_MARKER.pack((bid << 16) | k, *m, 0.014, 0, 0.0001)
                                for k, m in enumerate(markers))
        out = struct.pack("<i", frame_no)
        out += self._section(len(bodies), msets)
        out += self._section(0, b"")                       # legacy unlabeled markers
        out += self._section(len(bodies), rbs)
        out += self._section(0, b"")                       # skeletons
        if self._v41():
            out += self._section(0, b"")                   # assets (4.1+)
        out += self._section(len(bodies) * MARKERS_PER_BODY, labeled)
        out += self._section(0, b"")                       # force plates
        out += self._section(0, b"")                       # devices
        mid, tx_ticks = _ticks(ts), _ticks(ts + PROCESSING_S if tx is None else tx)
        received = min(_ticks(ts + CAMERA_TO_HOST_S), tx_ticks)
        out += struct.pack("<IIdQQQ", 0, 0, ts, mid, received, tx_ticks)
        if self._v41():   # precision timestamp: whole seconds and 2^-32 fractions of fTimestamp
            secs = math.floor(max(ts, 0.0))
            out += struct.pack("<II", secs, min(int((max(ts, 0.0) - secs) * 2**32), 2**32 - 1))
        out += struct.pack("<hi", 0x02 if models_changed else 0, 0)
        return out

    def _modeldef_payload(self) -> bytes:
        with self._lock:
            bodies = list(self._bodies)
        sets = []
        for bid, name in bodies:
            mnames = [f"Marker{k + 1}" for k in range(MARKERS_PER_BODY)]
            mset = _cstr(name) + struct.pack("<i", len(mnames)) + b"".join(_cstr(m) for m in mnames)
            rb = _cstr(name) + struct.pack("<ii3f", bid, -1, 0.0, 0.0, 0.0)
            rb += struct.pack("<i", MARKERS_PER_BODY)
            rb += b"".join(struct.pack("<3f", 0.01 * k, 0.0, 0.0) for k in range(MARKERS_PER_BODY))
            rb += b"".join(struct.pack("<i", 0) for _ in range(MARKERS_PER_BODY))
            if self.version >= (4, 0):
                rb += b"".join(_cstr(m) for m in mnames)
            sets += [(0, mset), (1, rb)]
        out = struct.pack("<i", len(sets))
        for dtype, body in sets:
            out += struct.pack("<i", dtype) + (struct.pack("<i", len(body)) if self._v41() else b"") + body
        return out

    def _serverinfo_payload(self) -> bytes:
        group = socket.inet_aton(self.multicast_group or "0.0.0.0")
        return (b"Motive (HIL stub)".ljust(256, b"\0") + bytes(self.app_version)
                + bytes((self.version[0], self.version[1], 0, 0))
                + struct.pack("<QH?", CLOCK_HZ, self.data_port, bool(self.multicast_group)) + group)

    # ---- command loop ----------------------------------------------------------------------
    def _expire(self) -> None:
        now = time.monotonic()
        with self._lock:
            for addr in [a for a, t in self._clients.items() if now - t > self.client_timeout]:
                del self._clients[addr]

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self._cmd.recvfrom(65536)
            except socket.timeout:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            try:
                self._handle(data, addr)
            except OSError:
                pass
            except Exception:  # whatever a client sends, the server keeps serving
                self.rejected += 1

    def _handle(self, data: bytes, addr: tuple) -> None:
        if len(data) < 4:
            self.rejected += 1
            return
        msg_id, n = struct.unpack_from("<HH", data)
        if n > len(data) - 4:
            self.rejected += 1
            return
        payload = data[4:4 + n]
        if msg_id == NAT_CONNECT:
            with self._lock:
                self._clients[addr] = time.monotonic()
            self._cmd.sendto(packet(NAT_SERVERINFO, self._serverinfo_payload()), addr)
        elif msg_id == NAT_KEEPALIVE:
            self.keepalives += 1
            with self._lock:
                if addr in self._clients:
                    self._clients[addr] = time.monotonic()
        elif msg_id == NAT_REQUEST_MODELDEF:
            self.modeldef_requests += 1
            self._cmd.sendto(packet(NAT_MODELDEF, self._modeldef_payload()), addr)
        elif msg_id == NAT_REQUEST:
            self._cmd.sendto(packet(NAT_RESPONSE, struct.pack("<i", 0)), addr)
        elif msg_id == NAT_ECHOREQUEST:
            self._cmd.sendto(packet(NAT_ECHORESPONSE, payload[:8] + struct.pack("<Q", _ticks(
                self.uptime()))), addr)
        else:
            self.rejected += 1
            self._cmd.sendto(packet(NAT_UNRECOGNIZED_REQUEST, b""), addr)


def _ticks(seconds: float) -> int:
    """Hi-res ticks of a time since start (never negative, never rounded up)."""
    return max(0, math.floor(seconds * CLOCK_HZ))


def multicast_loopback_works(group: str = DEFAULT_GROUP) -> bool:
    """Whether this OS delivers multicast on the loopback interface (tests skip otherwise)."""
    r = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        r.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        r.bind(("", 0))
        r.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                     socket.inet_aton(group) + socket.inet_aton("127.0.0.1"))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        s.sendto(b"probe", (group, r.getsockname()[1]))
        r.settimeout(0.5)
        return r.recv(16) == b"probe"
    except OSError:
        return False
    finally:
        r.close()
        s.close()
