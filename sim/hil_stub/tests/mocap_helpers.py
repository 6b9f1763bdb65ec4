"""Helpers shared by the mocap tests (named uniquely: pytest runs in importlib mode)."""
from __future__ import annotations

import select
import time


def run_until(clients, cond, timeout: float) -> bool:
    """Mainloops the upstream-style VRPN clients until cond() or timeout (wall s)."""
    end = time.time() + timeout
    while time.time() < end:
        for c in clients:
            c.mainloop()
        if cond():
            return True
        select.select([s for c in clients for s in c.socks], [], [], 0.01)
    return cond()


def wait(cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


def wire(st, sink) -> None:
    """Feeds `sink` from a running stub's mocap streamer, as Stub.start feeds its own servers."""
    sink.add([r.name for r in st.robots])
    with st.lock:
        st.mocap.sinks.append(sink)
