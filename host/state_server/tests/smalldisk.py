"""A small real filesystem for disk-fault tests: a tmpfs of a few MB mounted on a folder (needs
root, as in the project's container and CI), which can be filled up or remounted read-only."""
from __future__ import annotations

import contextlib
import os
import subprocess
from pathlib import Path

import pytest


def _mount(*args: str) -> None:
    r = subprocess.run(["mount", *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"mount {' '.join(args)}: {r.stderr.strip()}")


@contextlib.contextmanager
def small_disk(path: Path, size: str = "2m"):
    """Mount a tmpfs of `size` on path (created); unmount on exit."""
    if os.geteuid() != 0:
        pytest.fail("disk-fault tests mount a small tmpfs and must run as root "
                    "(the project's container and CI do)")
    path.mkdir(parents=True, exist_ok=True)
    _mount("-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path))
    try:
        yield path
    finally:
        # Lazy: also detaches mounts made inside it (read_only_over).
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def fill(disk: Path, name: str = "filler") -> int:
    """Write until the filesystem is full; returns the bytes written."""
    n = 0
    with open(disk / name, "wb", buffering=0) as f:
        chunk = b"\xa5" * 65536
        while True:
            try:
                n += f.write(chunk)
            except OSError:
                break
        # The last partial pages too, byte by byte in small writes.
        for size in (4096, 512, 1):
            while True:
                try:
                    f.write(b"\xa5" * size)
                    n += size
                except OSError:
                    break
    return n


def read_only(disk: Path) -> None:
    """Remount the whole filesystem read-only (fails while a file on it is open for writing)."""
    _mount("-o", "remount,ro", str(disk))


def read_only_over(folder: Path) -> None:
    """Make one folder read-only under a running writer: an empty read-only tmpfs mounted over
    it, so every new file there fails with EROFS (files already open keep their old home;
    the kernel refuses to remount a filesystem read-only while files are open for writing)."""
    _mount("-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder))
