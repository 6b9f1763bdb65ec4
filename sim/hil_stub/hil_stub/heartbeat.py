"""The stub's presence on the Zenoh bus (protocol/bus.md): a Heartbeat on
<prefix>/heartbeat/hil/0 once per mission second, role hil, state running, degraded (sim time
trails the clock by more than 1 s, or a robot is frozen or hung up) or stopping."""
from __future__ import annotations

import threading
import time

from mas_protocol import bus
from mas_protocol import zsession

LAG_DEGRADED_S = 1.0


class Heartbeater:
    def __init__(self, stub, connect: str | None = None, config_file: str | None = None,
                 prefix: str = zsession.DEFAULT_PREFIX):
        self.stub = stub
        self.session = zsession.open_client(connect or zsession.DEFAULT_ENDPOINT, config_file)
        self.key = bus.key_heartbeat(prefix, "hil", 0)
        self.pub = self.session.declare_publisher(self.key)
        self.seq = 0
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="hil-heartbeat", daemon=True)
        self._thread.start()

    def state(self) -> int:
        st = self.stub
        if st.error is not None:
            return bus.STATE_DEGRADED
        robots = list(st.robots)
        if st.lag > LAG_DEGRADED_S or any(r.faults.frozen or not r.pty.up for r in robots):
            return bus.STATE_DEGRADED
        return bus.STATE_RUNNING

    def _publish(self, state: int) -> None:
        hb = bus.Heartbeat(0xFFFF, self.seq, self.stub.clock.now(), bus.ROLE_HIL, state,
                           int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF)
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        self.pub.put(hb.encode())

    def _run(self) -> None:
        period = 1.0 / self.stub.scale        # 1 Hz on the mission clock
        while not self._stop.wait(period):
            self._publish(self.state())

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=3.0)
        try:
            self._publish(bus.STATE_STOPPING)
        finally:
            self.session.close()
