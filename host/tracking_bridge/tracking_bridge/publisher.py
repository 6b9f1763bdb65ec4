"""Bus side of the bridge: one declared Zenoh publisher per key with the QoS of protocol/bus.md
(poses best effort, congestion DROP, priority RealTime; status and heartbeat best effort, DROP).
Poses are not "express": Zenoh then batches only what queues while its sender is busy, which
cost about 45% less CPU per pose than express at the same delivery latency (bench/)."""
from __future__ import annotations

import zenoh
from mas_protocol import bus


def _declare(session, key: str, priority, express: bool):
    try:
        return session.declare_publisher(key, congestion_control=zenoh.CongestionControl.DROP,
                                         priority=priority, express=express,
                                         reliability=zenoh.Reliability.BEST_EFFORT)
    except TypeError:  # a binding without the (unstable) reliability argument
        return session.declare_publisher(key, congestion_control=zenoh.CongestionControl.DROP,
                                         priority=priority, express=express)


class BusPublisher:
    """Publishers for the mapped robots, declared once (declaring per sample costs latency)."""

    def __init__(self, session, prefix: str, robots: list[int]):
        self._pose = {r: _declare(session, bus.key_pose(prefix, r), zenoh.Priority.REAL_TIME, False)
                      for r in robots}
        self._status = {r: _declare(session, bus.key_tracking(prefix, r), zenoh.Priority.DATA, False)
                        for r in robots}
        self._heartbeat = _declare(session, bus.key_heartbeat(prefix, "bridge", 0),
                                   zenoh.Priority.DATA, False)

    def pose(self, robot: int, payload: bytes) -> None:
        self._pose[robot].put(payload)

    def status(self, robot: int, payload: bytes) -> None:
        self._status[robot].put(payload)

    def heartbeat(self, payload: bytes) -> None:
        self._heartbeat.put(payload)

    def close(self) -> None:
        for p in [*self._pose.values(), *self._status.values(), self._heartbeat]:
            try:
                p.undeclare()
            except Exception:  # the session may already be closed
                pass
