"""NatNet client (OptiTrack Motive), bitstream 3.x and 4.x: connect on the command port,
learn version, data port and multicast group from NAT_SERVERINFO, take rigid-body names from
the model definitions (re-requested when a frame says models changed or an unknown id shows
up), keep unicast subscriptions alive, and deliver every rigid body with its tracking flag."""
from __future__ import annotations

import logging
import select
import socket
import time

from . import natnet_wire as nw
from .base import RawPose, Source

log = logging.getLogger("tracking_bridge.natnet")
MODES = ("auto", "multicast", "unicast")


class NatNetSource(Source):
    """host:command_port is the server. local: our interface address (also where multicast is
    joined). mode "auto" follows the server's announcement. Frames are read from the data
    socket (multicast) and from the command socket (unicast replies come from the server to the
    address that connected)."""

    def __init__(self, url: str, rejects, host: str, command_port: int = 1510,
                 local: str | None = None, mode: str = "auto", group: str | None = None,
                 data_port: int | None = None, keepalive: float = 1.0, silence: float = 3.0,
                 request_version: tuple[int, int] = (4, 1)):
        super().__init__(url, rejects)
        if mode not in MODES:
            raise ValueError(f"natnet mode must be one of {MODES}, got {mode!r}")
        self.host, self.command_port = host, command_port
        self.local, self.mode, self.group, self.data_port = local, mode, group, data_port
        self.keepalive, self.silence = keepalive, silence
        self.request_version = request_version
        self.info: nw.ServerInfo | None = None
        self.names: dict[int, str] = {}
        self.modeldef_requests = 0
        self.frames = 0
        self.superseded = 0  # frames skipped because a newer one was already queued
        self.latency: float | None = None  # s inside the mocap system, newest frame (see Frame)
        self._last_modeldef_req = 0.0
        self._silent = False  # already warned that the stream went quiet
        self._modeldef_wanted = False

    # ---- connection loop -------------------------------------------------------------------
    def run(self) -> None:
        while not self._stop.is_set():
            try:
                self._session()
            except OSError as e:
                if not self._stop.is_set():
                    log.warning("NatNet %s:%d: %s; reconnecting", self.host, self.command_port, e)
            finally:
                self.connected.clear()
                self._close_all()
            self._stop.wait(1.0)

    def _session(self) -> None:
        cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socks.append(cmd)
        cmd.connect((self.host, self.command_port))   # learns our outgoing interface
        local = self.local or cmd.getsockname()[0]
        cmd.close()
        cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socks.append(cmd)
        cmd.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        cmd.bind((local, 0))
        server = (self.host, self.command_port)
        info = self._handshake(cmd, server)
        if info is None:
            return
        self.info = info
        multicast = info.multicast if self.mode == "auto" else self.mode == "multicast"
        watch = [cmd]
        if multicast:
            watch.append(self._data_socket(local, info))
        self.connects += 1
        self.connected.set()
        log.info("NatNet connected to %s (%s %d.%d.%d.%d, NatNet %d.%d, %s)", self.host,
                 info.app_name, *info.app_version, *info.version,
                 f"multicast {self.group or info.group}:{self.data_port or info.data_port}"
                 if multicast else "unicast")
        self._request_modeldef(cmd, server, force=True)
        last_data = last_keepalive = time.monotonic()
        while not self._stop.is_set():
            ready, _, _ = select.select(watch, [], [], 0.1)
            now = time.monotonic()
            newest = None
            for s in ready:
                for _ in range(256):  # drain what is queued; only the newest frame is delivered
                    try:
                        data = s.recv(65536, socket.MSG_DONTWAIT)
                    except BlockingIOError:
                        break
                    fr = self._packet(data, cmd, server)
                    if fr is not None:
                        if newest is not None:
                            self.superseded += 1
                        newest = (fr, time.monotonic())
            if newest is not None:
                last_data = now
                fr, recv = newest
                names, t = self.names, fr.timestamp
                self.latency = fr.system_latency(self.info.clock_hz)
                self._sink([RawPose(names.get(bid), bid, pos, quat, valid, t, recv)
                            for bid, pos, quat, valid in fr.bodies])
            if self._modeldef_wanted:
                self._request_modeldef(cmd, server)
            if not multicast and now - last_keepalive >= self.keepalive:
                cmd.sendto(nw.packet(nw.NAT_KEEPALIVE), server)
                last_keepalive = now
            if now - last_data > self.silence:
                (log.info if self._silent else log.warning)(
                    "NatNet %s: no frames for %.1f s; reconnecting", self.host, self.silence)
                self._silent = True
                return
            if ready:
                self._silent = False

    def _handshake(self, cmd: socket.socket, server: tuple) -> nw.ServerInfo | None:
        """NAT_CONNECT until NAT_SERVERINFO arrives (re-sent every second)."""
        start, warned = time.monotonic(), False
        while not self._stop.is_set():
            if not warned and time.monotonic() - start > 3.0:
                warned = True
                log.warning("NatNet %s:%d does not answer NAT_CONNECT (is Motive streaming, on this "
                            "interface and port?); still trying", self.host, self.command_port)
            try:
                cmd.sendto(nw.packet(nw.NAT_CONNECT, nw.connect_payload(self.request_version)), server)
            except OSError:
                pass
            deadline = time.monotonic() + 1.0
            while not self._stop.is_set() and time.monotonic() < deadline:
                ready, _, _ = select.select([cmd], [], [], 0.1)
                if not ready:
                    continue
                try:
                    msg_id, payload = nw.split_packet(cmd.recv(65536))
                    if msg_id == nw.NAT_SERVERINFO:
                        info = nw.parse_serverinfo(payload)
                        if info.version < (3, 0) or info.version >= (5, 0):
                            raise nw.ParseError("unsupported_version", f"NatNet {info.version}")
                        return info
                except nw.ParseError as e:
                    self.rejects.reject(e.reason, f"NatNet handshake: {e.detail}")
                except ConnectionRefusedError:
                    break
        return None

    def _data_socket(self, local: str, info: nw.ServerInfo) -> socket.socket:
        group = self.group or info.group
        port = self.data_port or info.data_port
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socks.append(s)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        s.bind(("", port))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                     socket.inet_aton(group) + socket.inet_aton(local))
        return s

    def _request_modeldef(self, cmd, server, force: bool = False) -> None:
        """At most one request per 0.5 s; a request asked for sooner is sent when that passes
        (a models-changed bit seen once must not be lost)."""
        now = time.monotonic()
        if force or now - self._last_modeldef_req >= 0.5:
            self._last_modeldef_req = now
            self._modeldef_wanted = False
            self.modeldef_requests += 1
            cmd.sendto(nw.packet(nw.NAT_REQUEST_MODELDEF), server)
        else:
            self._modeldef_wanted = True

    # ---- packets ---------------------------------------------------------------------------
    def _packet(self, data: bytes, cmd, server) -> nw.Frame | None:
        """Handles one datagram; returns it when it is a frame of data."""
        version = self.info.version
        try:
            msg_id, payload = nw.split_packet(data)
            if msg_id == nw.NAT_FRAMEOFDATA:
                fr = nw.parse_frame(payload, version)
            elif msg_id == nw.NAT_MODELDEF:
                names, complete = nw.parse_modeldef(payload, version)
                if not complete:
                    self.rejects.reject("modeldef_partial", "a model type we cannot walk")
                if names != self.names:
                    log.info("NatNet rigid bodies: %s",
                             ", ".join(f"{i}={n!r}" for i, n in sorted(names.items())))
                self.names = names
                return None
            else:
                return None  # server info refresh, responses, unrecognised-request replies
        except nw.ParseError as e:
            self.rejects.reject(e.reason, f"NatNet packet: {e.detail}")
            return None
        self.frames += 1
        if fr.models_changed or any(b[0] not in self.names for b in fr.bodies):
            self._request_modeldef(cmd, server)
        return fr
