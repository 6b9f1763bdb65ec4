"""The one interface every tracking source implements, and the sample it delivers."""
from __future__ import annotations

import abc
import threading
from dataclasses import dataclass
from typing import Callable


@dataclass(slots=True)
class RawPose:
    """One rigid-body sample as the source delivered it, still in the mocap frame.

    name: rigid-body name (VRPN tracker name, with "/<sensor>" for sensors > 0; NatNet model
    name, None until the model definitions arrived). body_id: NatNet streaming id (None for
    VRPN, whose numeric ids are per-connection and never identify a body). pos: metres.
    quat: (x, y, z, w), not necessarily normalised. valid: the source says tracked.
    source_time: the mocap clock, seconds (may be non-epoch). recv_time: time.monotonic() when
    the datagram or TCP segment was read.
    """
    name: str | None
    body_id: int | None
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    valid: bool
    source_time: float
    recv_time: float


Sink = Callable[[list[RawPose]], None]


class Source(abc.ABC):
    """A mocap stream run by its own thread. start(sink) returns at once; sink is called from
    the source thread with the samples of one read (a frame, or what one socket read brought),
    in order, so the bridge can hand a whole frame to the bus back to back; stop() ends and
    joins the thread. Bad input is counted in the shared RejectCounter and never ends the
    thread."""

    def __init__(self, url: str, rejects):
        self.url = url
        self.rejects = rejects
        self.connected = threading.Event()  # set while a stream is established
        self.connects = 0                   # successful (re)connections
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sink: Sink | None = None
        self._socks: list = []  # sockets the backend opened; _wake closes them all

    def start(self, sink: Sink) -> None:
        self._sink = sink
        self._stop.clear()
        self._thread = threading.Thread(target=self._run_guarded, name=f"source {self.url}",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake()
        if self._thread:
            self._thread.join(timeout=3.0)
            self._thread = None
        self.connected.clear()

    def _wake(self) -> None:
        """Unblock the thread: closing its sockets ends any blocking call on them."""
        self._close_all()

    def _close_all(self) -> None:
        socks, self._socks = self._socks, []
        for s in socks:
            try:
                s.close()
            except OSError:
                pass

    def _run_guarded(self) -> None:
        import logging
        log = logging.getLogger("tracking_bridge.source")
        while not self._stop.is_set():
            try:
                self.run()
                return
            except Exception:  # a bug in a backend must not silently end tracking
                log.exception("source %s failed; restarting", self.url)
                self.connected.clear()
                self._stop.wait(1.0)

    @abc.abstractmethod
    def run(self) -> None:
        """The source loop; returns when self._stop is set."""
