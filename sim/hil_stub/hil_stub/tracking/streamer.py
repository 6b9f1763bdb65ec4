"""Motion-capture behaviour of the stub: samples every robot's true pose at the mocap rate,
converts it to Motive's frame (protocol/frames.md: Y-up, metres, origin at the arena centre,
x_m = (x - W/2)/100, z_m = -(z - L/2)/100, rotation psi = phi about +y), adds noise, delays by
the latency, drops bodies that are "not tracked", and hands reports to the wire servers."""
from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass

from ..world import model as m


def arena_to_motive(x: float, z: float, phi: float, W: float, L: float, marker_h: float):
    """Arena pose (cm, rad) -> (position m (x, y, z), quaternion (x, y, z, w)) Y-up."""
    pos = ((x - W / 2) / 100.0, marker_h, -(z - L / 2) / 100.0)
    quat = (0.0, math.sin(phi / 2), 0.0, math.cos(phi / 2))
    return pos, quat


def motive_to_arena(pos, quat, W: float, L: float):
    """Inverse of arena_to_motive for a rotation about +y only (tests and tools)."""
    x = pos[0] * 100.0 + W / 2
    z = -pos[2] * 100.0 + L / 2
    qx, qy, qz, qw = quat
    # Forward axis +x_m rotated by the quaternion, projected on the floor.
    fx = 1 - 2 * (qy * qy + qz * qz)
    fz = 2 * (qx * qz - qw * qy)
    return x, z, math.atan2(-fz, fx)


@dataclass
class Track:
    name: str
    dropout_until: float = -1.0


class MocapStreamer:
    """Call sample(t, bodies) at the mocap rate and flush(t) often; `sinks` (tracking/sinks.py)
    get one frame per sample: send([(name, pos, quat, tracked)], stamp). Untracked bodies keep
    their last reported pose in the frame with tracked=False."""

    def __init__(self, world: m.World, names: list[str], sinks: list, seed: int, t_origin: float):
        self.p = world.mocap
        self.W, self.L = world.arena.width, world.arena.length
        self.rng = random.Random(seed)
        self.tracks = [Track(n) for n in names]
        self.sinks = sinks
        self.t_origin = t_origin       # mission time (s) at sim time 0
        self.pending: deque[tuple[float, list, float]] = deque()
        self.last: list[tuple[tuple, tuple] | None] = [None] * len(names)
        self.period = 1.0 / self.p.rate_hz
        self.next_t = 0.0
        self.sent = 0
        self.dropped_samples = 0
        for s in sinks:
            s.add(names)

    def set_rate(self, hz: float) -> None:
        if not hz > 0:
            raise ValueError("mocap rate must be > 0")
        self.period = 1.0 / hz

    def dropout(self, index: int, t: float, duration: float) -> None:
        self.tracks[index].dropout_until = max(self.tracks[index].dropout_until, t + duration)

    def tracked(self, index: int, t: float) -> bool:
        return t >= self.tracks[index].dropout_until

    def due(self, t: float) -> bool:
        return t >= self.next_t

    def sample(self, t: float, bodies) -> None:
        """bodies: objects with x, z, phi, in track order."""
        self.next_t += self.period
        if self.next_t < t:              # fell behind: do not burst, resynchronise
            self.next_t = t + self.period
        p = self.p
        rate = p.dropout_rate / 60.0 * self.period   # probability a dropout starts this sample
        frame = []
        for i, (tr, b) in enumerate(zip(self.tracks, bodies)):
            if rate and t >= tr.dropout_until and self.rng.random() < rate:
                tr.dropout_until = t + self.rng.uniform(*p.dropout_duration)
            if t < tr.dropout_until:
                self.dropped_samples += 1
                if self.last[i] is not None:
                    frame.append((tr.name, *self.last[i], False))
                continue
            x, z, phi = b.x, b.z, b.phi
            if p.position_noise:
                x += self.rng.gauss(0, p.position_noise / 10.0)
                z += self.rng.gauss(0, p.position_noise / 10.0)
            if p.heading_noise:
                phi += self.rng.gauss(0, p.heading_noise)
            pos, quat = arena_to_motive(x, z, phi, self.W, self.L, p.marker_height)
            self.last[i] = (pos, quat)
            frame.append((tr.name, pos, quat, True))
        self.pending.append((t + p.latency_ms / 1000.0, frame, self.t_origin + t))
        self.flush(t)

    def flush(self, t: float) -> None:
        q = self.pending
        while q and q[0][0] <= t:
            _, frame, stamp = q.popleft()
            for s in self.sinks:
                try:
                    s.send(frame, stamp)
                except OSError:    # a client going away must not stop the world
                    pass
            self.sent += sum(1 for f in frame if f[3])
