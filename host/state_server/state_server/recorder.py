"""Every disk write of the state server, off the bus path: producers (Zenoh callbacks, the step
loop) put write jobs on a bounded queue and never wait; one writer thread runs them in order.

When the queue is full a job is dropped and counted by kind (`journal`, `records`, `mcap`).
Bulk jobs (MCAP, per-step rows) may fill only part of the queue, so a slow disk drops them
before the journal and the event log. The first OSError (ENOSPC, EROFS, EIO ...) stops all
recording: later jobs are dropped and counted, and `on_error` is called once, from the writer
thread, with a DiskError saying what failed; the service then aborts the mission.

The journal goes through `JournalFeed`, which numbers its records: a dropped record leaves a
hole, after which the log on disk is left as it is (records skipped and counted) until the next
checkpoint, so the log is always a replayable prefix of the engine's inputs.
"""
from __future__ import annotations

import errno
import logging
import os
import threading
import time
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any, Callable

log = logging.getLogger("state_server.recorder")

KINDS = ("journal", "records", "mcap")


@dataclass(frozen=True)
class DiskError:
    errno: int | None
    kind: str          # which writes failed: "journal", "records" or "mcap"
    filename: str      # the file, when the OS named it
    message: str       # the OS's words, e.g. "No space left on device"

    @property
    def name(self) -> str:
        return errno.errorcode.get(self.errno, "error") if self.errno else "error"

    def __str__(self) -> str:
        return f"{self.message} ({self.kind}{': ' + self.filename if self.filename else ''})"


class Recorder:
    def __init__(self, max_items: int = 20000, max_bytes: int = 64 << 20, bulk_share: float = 0.5,
                 on_error: Callable[[DiskError], None] | None = None, log_interval_s: float = 10.0):
        if max_items < 2 or max_bytes < 1 or not 0 < bulk_share <= 1:
            raise ValueError("recorder: max_items >= 2, max_bytes >= 1, 0 < bulk_share <= 1")
        self.max_items = max_items
        self.max_bytes = max_bytes
        self._bulk_items = max(1, int(max_items * bulk_share))
        self._bulk_bytes = max(1, int(max_bytes * bulk_share))
        self._q: deque = deque()
        self._bytes = 0
        self._cv = threading.Condition()
        self._busy = False
        self._closing = False
        self.on_error = on_error
        self.where: dict[str, str] = {}   # kind -> file or folder named when the OS names none
        self.error: DiskError | None = None
        self.dropped: Counter[str] = Counter()
        self.written: Counter[str] = Counter()
        self.max_queued = 0
        self._log_interval = log_interval_s
        self._last_drop_log = -1e9
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    # --- producers --------------------------------------------------------------------------
    def put(self, kind: str, fn: Callable[..., Any], *args: Any, size: int = 0,
            bulk: bool = False, wait: float = 0.0) -> bool:
        """Queue fn(*args) for the writer thread; False (and counted) when it was dropped.
        Never waits unless `wait` > 0 (only the shutdown path waits for room)."""
        end = time.monotonic() + wait
        with self._cv:
            items, nbytes = (self._bulk_items, self._bulk_bytes) if bulk else (self.max_items, self.max_bytes)

            def full() -> bool:
                return len(self._q) >= items or bool(self._q and self._bytes + size > nbytes)
            while wait > 0 and full() and self.error is None and not self._closing \
                    and time.monotonic() < end:
                self._cv.wait(min(0.1, max(0.0, end - time.monotonic())))
            if self.error is not None or self._closing:
                self.dropped[kind] += 1
                return False
            if full():
                self.dropped[kind] += 1
                self._log_drop(kind)
                return False
            self._q.append((kind, fn, args, size))
            self._bytes += size
            self.max_queued = max(self.max_queued, len(self._q))
            self._cv.notify()
        return True

    def _log_drop(self, kind: str) -> None:
        now = time.monotonic()
        if now - self._last_drop_log >= self._log_interval:
            self._last_drop_log = now
            log.warning("recording queue full (%d jobs, %d bytes): %s job dropped; dropped so far %s",
                        len(self._q), self._bytes, kind, dict(self.dropped))

    def queued(self) -> int:
        with self._cv:
            return len(self._q) + (1 if self._busy else 0)

    def drain(self, timeout: float) -> bool:
        """Wait until every queued job ran (or recording stopped on an error); False on timeout."""
        end = time.monotonic() + timeout
        with self._cv:
            while (self._q or self._busy) and self.error is None:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(min(left, 0.1))
        return True

    def close(self, timeout: float = 30.0) -> bool:
        """Run what is queued (up to timeout), then stop the thread. False if jobs were left."""
        done = self.drain(timeout)
        with self._cv:
            self._closing = True
            left = len(self._q)
            for kind, *_ in self._q:
                self.dropped[kind] += 1
            self._q.clear()
            self._bytes = 0
            self._cv.notify_all()
        self._thread.join(timeout=1.0 if done else 0.1)
        if left:
            log.error("recording stopped with %d jobs not written", left)
        return done and not left

    def stats(self) -> dict[str, Any]:
        with self._cv:
            return {"written": dict(self.written), "dropped": dict(self.dropped),
                    "max_queued": self.max_queued, "queue_limit": self.max_items,
                    "disk_error": str(self.error) if self.error else None}

    # --- the writer thread ------------------------------------------------------------------
    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._q and not self._closing:
                    self._cv.wait()
                if not self._q:
                    return
                kind, fn, args, size = self._q.popleft()
                self._bytes -= size
                self._busy = True
            try:
                if self.error is None:
                    fn(*args)
                    self.written[kind] += 1
                else:
                    self.dropped[kind] += 1
            except OSError as e:
                self._fail(kind, fn, e)
            except Exception:     # a bug in one writer must not stop the others
                log.exception("recording job %s failed", getattr(fn, "__qualname__", fn))
                self.dropped[kind] += 1
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    def _fail(self, kind: str, fn: Callable, e: OSError) -> None:
        name = os.fspath(e.filename) if e.filename else self.where.get(kind, "")
        err = DiskError(e.errno, kind, name,
                        os.strerror(e.errno) if e.errno else str(e))
        with self._cv:
            self.dropped[kind] += 1
            first = self.error is None
            if first:
                self.error = err
                # Nothing more can be written: free what is queued at once.
                for k, *_ in self._q:
                    self.dropped[k] += 1
                self._q.clear()
                self._bytes = 0
        if first:
            log.error("recording stopped: %s (in %s)", err, getattr(fn, "__qualname__", fn))
            if self.on_error is not None:
                try:
                    self.on_error(err)
                except Exception:
                    log.exception("disk-error handler failed")


def is_disk_full_or_read_only(err: DiskError | None) -> bool:
    return err is not None and err.errno in (errno.ENOSPC, errno.EROFS, errno.EDQUOT)


class JournalFeed:
    """The journal's records through the recorder, numbered so a dropped one is noticed (see the
    module docstring). Producer methods are called under the service lock, in engine order."""

    def __init__(self, journal, recorder: Recorder):
        self.journal = journal
        self.recorder = recorder
        self.needs_checkpoint = False     # a record was dropped: checkpoint at the next step
        self.skipped = 0                  # records not written because of an earlier hole
        self.wait = 0.0                   # s a record may wait for room (set only while closing)
        self._sent = 0
        self._seen = 0                    # writer side: number of the last record handled
        self.written = 0                  # writer side: every record up to this one is on disk
        self._suspended = False

    def append(self, method: str, *args: Any, size: int = 0) -> None:
        self._sent += 1
        if not self.recorder.put("journal", self._write, self._sent, method, args, size=size,
                                   wait=self.wait):
            self.needs_checkpoint = True

    def checkpoint(self, arrays: dict, meta: dict) -> None:
        self._sent += 1
        size = sum(getattr(a, "nbytes", 0) for a in arrays.values())
        if self.recorder.put("journal", self._checkpoint, self._sent, arrays, meta, size=size,
                               wait=self.wait):
            self.needs_checkpoint = False
        else:
            self.needs_checkpoint = True

    def sync(self) -> None:
        self.recorder.put("journal", self._sync, wait=self.wait)

    def maybe_sync(self) -> None:
        self.recorder.put("journal", self.journal.maybe_sync, bulk=True)

    def close(self) -> None:
        self.recorder.put("journal", self.journal.close, wait=self.wait)

    # writer thread
    def _write(self, n: int, method: str, args: tuple) -> None:
        hole = n != self._seen + 1
        self._seen = n
        if hole and not self._suspended:
            log.error("journal record %d was dropped: the journal stops until the next checkpoint", n - 1)
        if hole or self._suspended:
            self._suspended = True
            self.skipped += 1
            return
        getattr(self.journal, method)(*args)
        self.written = n

    @property
    def last_sent(self) -> int:
        """Number of the last record appended (compare with `written`)."""
        return self._sent

    def _checkpoint(self, n: int, arrays: dict, meta: dict) -> None:
        self._seen = n
        self.journal.checkpoint_arrays(arrays, meta)
        self.written = n
        if self._suspended:
            log.info("journal resumed from a checkpoint")
        self._suspended = False

    def _sync(self) -> None:
        if not self._suspended:
            self.journal.sync()
