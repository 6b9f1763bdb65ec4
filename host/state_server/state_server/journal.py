"""Crash safety: a checkpoint of the engine plus an append-only log of every engine input since
it (accepted observations, each step's footprint poses, run metadata), so that a server killed
with SIGKILL and restarted resumes the identical map with no accepted observation missing.

Files in the journal folder: checkpoint.npz (atomic replace) naming generation G, and log-G.bin.
Record: u32 length, u32 crc32 of the body, body = 1 type byte + payload. Writes go straight to
the OS (os.write, no user-space buffer), which is all a SIGKILL needs; fsync guards power loss
("always" per record, "interval" at most every fsync_interval_s, "never").
"""
from __future__ import annotations

import json
import os
import struct
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mas_protocol import bus

from .config import Config
from .engine import MapEngine, StepResult

REC_OBS = b"O"     # payload: the accepted bus observation (kind O) as received
REC_STEP = b"S"    # payload: u32 step, f64 now, u16 count, count x (u16 id, f64 x, f64 z)
REC_META = b"J"    # payload: UTF-8 JSON object merged into the run metadata
_HEAD = struct.Struct("<II")
_POSE = struct.Struct("<Hdd")


@dataclass
class Recovered:
    engine: MapEngine
    meta: dict = field(default_factory=dict)
    steps_replayed: int = 0
    observations_replayed: int = 0
    pending_observations: int = 0     # accepted but not yet stepped: applied at the next step
    truncated_bytes: int = 0          # torn tail of the log that was cut off
    last_result: StepResult | None = None
    # (robot id, sender epoch, seq, crc32 of the payload) of each observation in the log, in
    # order: the receiver's sequence state is replayed from the checkpoint's through them
    obs_log: list = field(default_factory=list)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _read_records(path: Path) -> tuple[list[bytes], int]:
    """Valid record bodies in order and the byte offset where valid data ends."""
    if not path.exists():
        return [], 0
    data = path.read_bytes()
    out, off = [], 0
    while off + _HEAD.size <= len(data):
        length, crc = _HEAD.unpack_from(data, off)
        end = off + _HEAD.size + length
        if length < 1 or end > len(data):
            break
        body = data[off + _HEAD.size:end]
        if zlib.crc32(body) != crc:
            break
        out.append(body)
        off = end
    return out, off


class Journal:
    """Not thread-safe: the service calls it under the lock that also guards the engine, so the
    log order is exactly the order the engine saw its inputs."""

    def __init__(self, folder: str | Path, fsync: str = "interval", fsync_interval_s: float = 1.0):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.fsync = fsync
        self.fsync_interval = fsync_interval_s
        self.generation = 0
        self._fd: int | None = None
        self._last_sync = time.monotonic()
        self._dirty = False

    @property
    def checkpoint_path(self) -> Path:
        return self.folder / "checkpoint.npz"

    def log_path(self, gen: int | None = None) -> Path:
        return self.folder / f"log-{self.generation if gen is None else gen}.bin"

    # --- recovery ---------------------------------------------------------------------------
    def recover(self, cfg: Config) -> Recovered:
        """Rebuild the engine from the checkpoint and the log, cut a torn tail, and open the
        log for appending. A fresh folder gives a fresh engine."""
        engine = MapEngine(cfg)
        rec = Recovered(engine)
        if self.checkpoint_path.exists():
            with np.load(self.checkpoint_path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
            self.generation = int(arrays.pop("generation"))
            rec.meta = json.loads(str(arrays.pop("meta")))
            engine.load_state(arrays)
        for old in self.folder.glob("log-*.bin"):
            if old != self.log_path():
                old.unlink()
        bodies, good = _read_records(self.log_path())
        path = self.log_path()
        if path.exists() and path.stat().st_size > good:
            rec.truncated_bytes = path.stat().st_size - good
            with open(path, "r+b") as f:
                f.truncate(good)
        for body in bodies:
            self._replay(engine, rec, body)
        rec.pending_observations = sum(len(p.entries) for p in engine.pending)
        self._open()
        return rec

    @staticmethod
    def _replay(engine: MapEngine, rec: Recovered, body: bytes) -> None:
        kind, payload = body[:1], body[1:]
        if kind == REC_OBS:
            msg = bus.decode(payload, "obs")
            engine.queue_observation(msg.robot_id, msg.entries)
            rec.observations_replayed += 1
            rec.obs_log.append((msg.robot_id, msg.epoch, msg.seq, zlib.crc32(payload)))
        elif kind == REC_STEP:
            step, now, n = struct.unpack_from("<IdH", payload)
            poses = [_POSE.unpack_from(payload, 14 + _POSE.size * k) for k in range(n)]
            if step != engine.step_count + 1:
                raise RuntimeError(f"journal step {step} does not follow {engine.step_count}")
            rec.last_result = engine.step(poses=[(int(r), x, z) for r, x, z in poses], now=now)
            rec.steps_replayed += 1
        elif kind == REC_META:
            rec.meta.update(json.loads(payload.decode("utf-8")))
        else:
            raise RuntimeError(f"unknown journal record type {kind!r}")

    # --- appending ---------------------------------------------------------------------------
    def _open(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
        self._fd = os.open(self.log_path(), os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)

    def _append(self, body: bytes) -> None:
        if self._fd is None:
            raise RuntimeError("journal not opened: call recover() first")
        os.write(self._fd, _HEAD.pack(len(body), zlib.crc32(body)) + body)
        self._dirty = True
        if self.fsync == "always":
            self.sync()
        elif self.fsync == "interval" and time.monotonic() - self._last_sync >= self.fsync_interval:
            self.sync()

    def log_observation(self, payload: bytes) -> None:
        self._append(REC_OBS + bytes(payload))

    def log_step(self, step: int, now: float, poses: list[tuple[int, float, float]]) -> None:
        body = [REC_STEP, struct.pack("<IdH", step, now, len(poses))]
        body += [_POSE.pack(r, x, z) for r, x, z in poses]
        self._append(b"".join(body))

    def log_meta(self, items: dict) -> None:
        self._append(REC_META + json.dumps(items, sort_keys=True).encode("utf-8"))

    def sync(self) -> None:
        if self._fd is not None and self._dirty and self.fsync != "never":
            os.fsync(self._fd)
        self._dirty = False
        self._last_sync = time.monotonic()

    def maybe_sync(self) -> None:
        """Honour the interval policy when no record arrives to trigger it."""
        if self.fsync == "interval" and time.monotonic() - self._last_sync >= self.fsync_interval:
            self.sync()

    def checkpoint(self, engine: MapEngine, meta: dict) -> None:
        """Write the engine state as generation G+1 and start log-(G+1). Call between steps
        with no observation pending (the service does it right after a step, under its lock)."""
        if engine.pending:
            raise RuntimeError("checkpoint with pending observations would lose them")
        self.checkpoint_arrays(engine.state_arrays(), meta)

    def checkpoint_arrays(self, arrays: dict, meta: dict) -> None:
        """checkpoint() from a copy of the engine state taken between steps (the service's
        writer thread writes it while the engine goes on)."""
        nxt = self.generation + 1
        tmp = self.folder / "checkpoint.tmp.npz"
        with open(tmp, "wb") as f:
            np.savez_compressed(f, generation=np.array(nxt), meta=np.array(json.dumps(meta)),
                                **arrays)
            f.flush()
            os.fsync(f.fileno())
        old = self.log_path()
        self.generation = nxt
        self._open()
        os.replace(tmp, self.checkpoint_path)
        _fsync_dir(self.folder)
        old.unlink(missing_ok=True)
        self._dirty = False

    def close(self) -> None:
        if self._fd is not None:
            self.sync()
            os.close(self._fd)
            self._fd = None
