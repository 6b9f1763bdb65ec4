"""Adapters from the mocap streamer's frames to the wire servers in hil_stub/mocap/ (VRPN and
NatNet). A frame is [(name, pos m, quat xyzw, tracked)] with one stamp (mission seconds)."""
from __future__ import annotations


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
