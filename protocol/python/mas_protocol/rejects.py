"""Counted, rate-limited rejection of bad input (protocol/bus.md: reject, count, log once per
reason per interval, never crash)."""
from __future__ import annotations

import logging
import threading
import time
from collections import Counter


class RejectCounter:
    """Thread-safe counts of rejected inputs by reason, logging each reason at most once per
    `interval` seconds (with how many were suppressed)."""

    def __init__(self, logger: logging.Logger, interval: float = 10.0):
        self._log = logger
        self._interval = interval
        self._lock = threading.Lock()
        self.counts: Counter[str] = Counter()
        self._last_logged: dict[str, float] = {}
        self._suppressed: Counter[str] = Counter()

    def reject(self, reason: str, detail: str = "") -> None:
        now = time.monotonic()
        with self._lock:
            self.counts[reason] += 1
            last = self._last_logged.get(reason)
            if last is not None and now - last < self._interval:
                self._suppressed[reason] += 1
                return
            self._last_logged[reason] = now
            suppressed = self._suppressed.pop(reason, 0)
        more = f" ({suppressed} more since last report)" if suppressed else ""
        self._log.warning("rejected input: %s%s%s", reason, f": {detail}" if detail else "", more)

    def total(self) -> int:
        with self._lock:
            return sum(self.counts.values())

    def snapshot(self) -> dict[str, int]:
        with self._lock:
            return dict(self.counts)
