"""Adapters from the mocap streamer's frames to the wire servers in hil_stub/mocap/ (VRPN and
NatNet). A frame is [(name, pos m, quat xyzw, tracked)] with one stamp (mission seconds)."""
from __future__ import annotations

import threading
from collections import deque


class VrpnSink:
    """VRPN has no "lost" flag: an untracked body simply sends no reports (as Motive does)."""

    def __init__(self, server):
        self.server = server

    def add(self, names: list[str]) -> None:
        for n in names:
            self.server.add_tracker(n)

    def send(self, frame: list, stamp: float) -> None:
        items = [(name, pos, quat, stamp, 0) for name, pos, quat, ok in frame if ok]
        if items:
            self.server.report_many(items)


class NatNetSink:
    """NatNet frames carry every model, untracked ones with the tracking-valid bit clear.
    Streaming ids are 1.. in robot order; the frame number counts frames sent."""

    def __init__(self, server):
        self.server = server
        self.ids: dict[str, int] = {}
        self.frame_no = 0

    def add(self, names: list[str]) -> None:
        self.ids = {n: i + 1 for i, n in enumerate(names)}
        self.server.set_bodies([(i, n) for n, i in self.ids.items()])

    def send(self, frame: list, stamp: float) -> None:
        self.frame_no += 1
        bodies = [(self.ids[name], pos, quat, ok) for name, pos, quat, ok in frame]
        self.server.send_frame(self.frame_no, bodies, timestamp=stamp)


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
