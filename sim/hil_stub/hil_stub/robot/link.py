"""The serial link between the host (pty) and the robot's UART, in sim time: paced at
baud / bits_per_byte bytes per sim second in each direction (115200 8N1 = 11520 B/s), with the
fault model (corruption, drops, added latency) applied per direction."""
from __future__ import annotations

import random
from collections import deque
from dataclasses import dataclass

from ..world.model import Faults


@dataclass
class LinkStats:
    to_robot: int = 0       # bytes delivered to the UART
    to_host: int = 0        # bytes delivered to the pty
    corrupted: int = 0
    dropped: int = 0


class FaultedQueue:
    """Bytes in flight in one direction: (release sim time, byte). Pacing happens on the way
    out (take()), so a byte's release time is when its last bit has arrived."""

    def __init__(self, rate: float):
        self.rate = rate            # bytes per sim second
        self.q: deque[tuple[float, int]] = deque()
        self.credit = 0.0

    def put(self, data: bytes, t: float, faults: Faults, applies: bool, rng: random.Random,
            stats: LinkStats) -> None:
        delay = faults.latency_ms / 1000.0 if applies else 0.0
        corrupt = faults.corrupt_rate if applies else 0.0
        drop = faults.drop_rate if applies else 0.0
        for b in data:
            if drop and rng.random() < drop:
                stats.dropped += 1
                continue
            if corrupt and rng.random() < corrupt:
                b ^= 1 << rng.randrange(8)
                stats.corrupted += 1
            self.q.append((t + delay, b))

    def tick(self, dt: float) -> None:
        """Grant dt worth of line time."""
        self.credit += self.rate * dt

    def take(self, t: float) -> bytes:
        """Bytes whose release time has come, as far as the line time allows. Line time with
        nothing to send is lost (an idle line banks at most one byte)."""
        out = bytearray()
        q = self.q
        while q and self.credit >= 1.0 and q[0][0] <= t:
            out.append(q.popleft()[1])
            self.credit -= 1.0
        if not q or q[0][0] > t:
            self.credit = min(self.credit, 1.0)
        return bytes(out)

    def clear(self) -> None:
        self.q.clear()
        self.credit = 0.0


class Link:
    """Both directions of one robot's link. rx = host -> robot, tx = robot -> host. The UART
    shifts bytes at the baud rate; the faults (radio) then drop, damage or delay them, so added
    latency delays the stream without slowing it. Host -> robot bytes are delivered as they
    arrive at the UART: if the firmware's 64-byte ring is full they are lost, as on the robot."""

    def __init__(self, baud: int, bits_per_byte: int, faults: Faults, rng: random.Random):
        self.rate = baud / bits_per_byte
        self.faults = faults
        self.rng = rng
        self.stats = LinkStats()
        self.rx = FaultedQueue(self.rate)
        self.tx_credit = 0.0
        self.tx_air: deque[tuple[float, int]] = deque()

    def _applies(self, direction: str) -> bool:
        return self.faults.direction in (direction, "both")

    def from_host(self, data: bytes, t: float) -> None:
        self.rx.put(data, t, self.faults, self._applies("rx"), self.rng, self.stats)

    def to_robot(self, t: float, dt: float) -> bytes:
        self.rx.tick(dt)
        out = self.rx.take(t)
        self.stats.to_robot += len(out)
        return out

    def tx_budget(self, dt: float) -> int:
        """Bytes the UART can finish sending in the next dt."""
        self.tx_credit += self.rate * dt
        return int(self.tx_credit)

    def from_robot(self, data: bytes, t: float, budget: int) -> None:
        """Bytes sent by the UART during the step ending at t (at most `budget`)."""
        self.tx_credit -= len(data)
        if len(data) < budget:
            self.tx_credit = min(self.tx_credit, 1.0)
        if not data:
            return
        f = self.faults
        if self._applies("tx") and (f.latency_ms or f.corrupt_rate or f.drop_rate):
            q = FaultedQueue(0)
            q.put(data, t, f, True, self.rng, self.stats)
            self.tx_air.extend(q.q)
        else:
            self.tx_air.extend((t, b) for b in data)

    def to_host(self, t: float) -> bytes:
        out = bytearray()
        q = self.tx_air
        while q and q[0][0] <= t:
            out.append(q.popleft()[1])
        self.stats.to_host += len(out)
        return bytes(out)

    def clear(self) -> None:
        self.rx.clear()
        self.tx_credit = 0.0
        self.tx_air.clear()
