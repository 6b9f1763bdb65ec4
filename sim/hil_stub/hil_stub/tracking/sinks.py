"""Adapters from the mocap streamer's frames to the wire servers in hil_stub/mocap/ (VRPN and
NatNet). A frame is [(name, pos m, quat xyzw, tracked)] with one stamp (mission seconds).

A mocap system cannot report a pose before the moment it describes, but the world may compute a
pose slightly before the mission clock reaches its time (it steps, then waits). Given the
mission clock, a sink therefore holds each frame until the clock has reached its stamp, so no
client ever receives a time from its future. Run the sinks behind AsyncSink: the hold then
delays only the mocap thread, never the world."""
from __future__ import annotations

import threading
import time
from collections import deque

MAX_HOLD_S = 0.05  # mission s; a stamp further ahead than this is a caller bug: sent as "now"


class Hold:
    """Waits for the mission clock (an object with now() and scale, e.g.
    mas_protocol.clock.MissionClock) to reach a stamp. `clamped` counts stamps that were more
    than max_hold ahead and were replaced by the clock's time."""

    def __init__(self, clock, max_hold: float = MAX_HOLD_S):
        self.clock = clock
        self.max_hold = max_hold
        self.held = 0
        self.clamped = 0

    def until(self, stamp: float) -> float:
        """Returns once clock.now() >= the returned stamp (stamp itself, or now if clamped)."""
        now = self.clock.now()
        if stamp <= now:
            return stamp
        if stamp - now > self.max_hold:
            self.clamped += 1
            return now
        self.held += 1
        while stamp > now:
            time.sleep((stamp - now) / self.clock.scale)
            now = self.clock.now()
        return stamp


class VrpnSink:
    """VRPN has no "lost" flag: an untracked body simply sends no reports (as Motive does).
    Report times are the stamps: mission time of the pose (held until reached when `clock`)."""

    def __init__(self, server, clock=None):
        self.server = server
        self.hold = Hold(clock) if clock is not None else None
        if clock is not None:
            server.clock = clock.now   # descriptions and pongs on the reports' clock too

    def add(self, names: list[str]) -> None:
        for n in names:
            self.server.add_tracker(n)

    def send(self, frame: list, stamp: float) -> None:
        tracked = [(name, pos, quat) for name, pos, quat, ok in frame if ok]
        if not tracked:
            return
        if self.hold:
            stamp = self.hold.until(stamp)
        self.server.report_many([(name, pos, quat, stamp, 0) for name, pos, quat in tracked])


class NatNetSink:
    """NatNet frames carry every model, untracked ones with the tracking-valid bit clear.
    Streaming ids are 1.. in robot order; the frame number counts frames sent.

    Frame times count seconds since the server started, as Motive's do. With `clock` (the
    mission clock) the server is put on it: a frame's time is its stamp minus the server's
    start in mission time, Transmit is the mission time it leaves. Without a clock the first
    frame is anchored at the server's uptime and later ones follow their stamps."""

    def __init__(self, server, clock=None):
        self.server = server
        self.ids: dict[str, int] = {}
        self.frame_no = 0
        self.clock = clock
        self.hold = Hold(clock) if clock is not None else None
        self._start: float | None = None   # mission time of the server's start
        if clock is not None:
            server.set_clock(clock.now)
            self._start = clock.now() - server.uptime()

    def add(self, names: list[str]) -> None:
        self.ids = {n: i + 1 for i, n in enumerate(names)}
        self.server.set_bodies([(i, n) for n, i in self.ids.items()])

    def send(self, frame: list, stamp: float) -> None:
        self.frame_no += 1
        bodies = [(self.ids[name], pos, quat, ok) for name, pos, quat, ok in frame]
        transmit = None
        if self.hold:
            stamp = self.hold.until(stamp)
            transmit = self.clock.now() - self._start
        elif self._start is None:
            self._start = stamp - self.server.uptime()
        self.server.send_frame(self.frame_no, bodies, timestamp=stamp - self._start, transmit=transmit)


class AsyncSink:
    """Runs another sink's sends on its own thread so a mocap client that stops reading (the
    wire servers block up to their socket timeout) never stalls the world. Frames queue up to
    `maxlen`; beyond that the oldest are dropped and counted, as a late pose is worthless."""

    def __init__(self, sink, maxlen: int = 256):
        self.sink = sink
        self.q: deque = deque()
        self.maxlen = maxlen
        self.dropped = 0
        self._cv = threading.Condition()
        self._stop = False
        self._t = threading.Thread(target=self._run, name="hil-mocap-send", daemon=True)
        self._t.start()

    def add(self, names: list[str]) -> None:
        self.sink.add(names)

    def send(self, frame: list, stamp: float) -> None:
        with self._cv:
            if len(self.q) >= self.maxlen:
                self.q.popleft()
                self.dropped += 1
            self.q.append((frame, stamp))
            self._cv.notify()

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self.q and not self._stop:
                    self._cv.wait(0.5)
                if self._stop:
                    return
                frame, stamp = self.q.popleft()
            try:
                self.sink.send(frame, stamp)
            except OSError:
                pass

    def stop(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify()
        self._t.join(timeout=3.0)
