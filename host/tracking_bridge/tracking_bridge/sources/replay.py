"""Replay of recorded mocap samples (replay://file.csv[?speed=N&loop=1]) at their original
timing or N times faster, and the recorder that writes such files (--record)."""
from __future__ import annotations

import csv
import logging
import math
import threading
import time

from .base import RawPose, Source

log = logging.getLogger("tracking_bridge.replay")
COLUMNS = ["t", "name", "id", "x", "y", "z", "qx", "qy", "qz", "qw", "valid"]


def read_rows(path: str, rejects) -> list[RawPose]:
    """Rows of a recording (mocap frame: t source s, name, id, x y z m, quaternion, valid 0/1);
    malformed rows are counted ("bad_row") and skipped; rows must be in time order."""
    out: list[RawPose] = []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: not a pose recording, missing columns {missing}")
        for line, row in enumerate(reader, start=2):
            try:
                t = float(row["t"])
                vals = [float(row[c]) for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
                if not math.isfinite(t) or (out and t < out[-1].source_time):
                    raise ValueError("time not finite or going backwards")
                bid = int(row["id"]) if row["id"] not in ("", None) else None
                valid = row["valid"].strip() in ("1", "true", "True")
            except (TypeError, ValueError, AttributeError) as e:
                rejects.reject("bad_row", f"{path}:{line}: {e}")
                continue
            out.append(RawPose(row["name"] or None, bid, tuple(vals[:3]), tuple(vals[3:]), valid, t, 0.0))
    return out


class ReplaySource(Source):
    """Plays `rows` with the recorded spacing divided by `speed` (> 0); loop repeats forever.
    `finished` is set after the last row of a non-looping replay."""

    def __init__(self, url: str, rejects, path: str, speed: float = 1.0, loop: bool = False):
        super().__init__(url, rejects)
        if not (speed > 0 and math.isfinite(speed)):
            raise ValueError(f"replay speed must be > 0, got {speed}")
        self.path, self.speed, self.loop = path, speed, loop
        self.rows = read_rows(path, rejects)
        self._frames = _frames(self.rows)
        self.finished = threading.Event()

    def run(self) -> None:
        if not self.rows:
            log.warning("replay %s: no rows", self.path)
            self.finished.set()
            return
        self.connects += 1
        self.connected.set()
        t0 = self.rows[0].source_time
        while not self._stop.is_set():
            start = time.monotonic()
            for frame in self._frames:
                due = start + (frame[0].source_time - t0) / self.speed
                wait = due - time.monotonic()
                if wait > 0 and self._stop.wait(wait):
                    return
                now = time.monotonic()
                self._sink([RawPose(r.name, r.body_id, r.pos, r.quat, r.valid, r.source_time, now)
                            for r in frame])
            if not self.loop:
                break
        self.finished.set()


def _frames(rows: list) -> list[list]:
    """Consecutive rows with one source time: one recorded frame, delivered together."""
    frames: list[list] = []
    for r in rows:
        if frames and frames[-1][0].source_time == r.source_time:
            frames[-1].append(r)
        else:
            frames.append([r])
    return frames


class Recorder:
    """Writes every sample the sources deliver (before any filtering) as a replayable CSV."""

    def __init__(self, path: str):
        self._f = open(path, "w", newline="")
        self._w = csv.writer(self._f)
        self._w.writerow(COLUMNS)
        self._lock = threading.Lock()

    def write(self, p: RawPose) -> None:
        with self._lock:
            if self._f.closed:
                return
            self._w.writerow([repr(p.source_time), p.name or "", "" if p.body_id is None else p.body_id,
                              *map(repr, p.pos), *map(repr, p.quat), 1 if p.valid else 0])

    def close(self) -> None:
        with self._lock:
            self._f.close()
