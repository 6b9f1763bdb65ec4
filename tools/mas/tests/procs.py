"""Processes still running whose command line mentions a marker (a run folder path): what a
test checks to prove a command left no orphan behind."""
import os
import time


def running_with(marker: str) -> list[tuple[int, str]]:
    out = []
    me = os.getpid()
    for d in os.listdir("/proc"):
        if not d.isdigit() or int(d) == me:
            continue
        try:
            with open(f"/proc/{d}/cmdline", "rb") as f:
                cmd = f.read().replace(b"\0", b" ").decode("utf-8", "replace")
            with open(f"/proc/{d}/stat", "rb") as f:
                state = f.read().rsplit(b")", 1)[1].split()[0]
        except OSError:
            continue
        if marker in cmd and state != b"Z":
            out.append((int(d), cmd.strip()))
    return out


def wait_none_with(marker: str, timeout: float = 20.0) -> list[tuple[int, str]]:
    """[] once no process mentions marker; else what still runs after timeout."""
    end = time.monotonic() + timeout
    while True:
        left = running_with(marker)
        if not left or time.monotonic() > end:
            return left
        time.sleep(0.2)
