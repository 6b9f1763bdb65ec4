"""The state server is the rendezvous every other process connects to (protocol/bus.md), so its
Zenoh session forwards the tracking bridge's poses to the agent hosts. Its own handling of a
sample (which takes the server's lock, held by every map step) must not hold that forwarding up:
a busy server would otherwise delay every robot's poses at once, and each agent would stop on a
stale pose. (Checked when the full stack's agents were seen stopping on stale poses together at
x5: Zenoh forwards to the other sessions whatever the server's own subscriber is waiting for, so
the cause lies elsewhere.)"""
import threading
import time

from mas_protocol import bus

from zbus import Client, wait_for


def test_poses_reach_agents_while_the_server_is_busy(live_server, endpoint):
    srv = live_server(robots={1}).server
    bridge, agent = Client(endpoint), Client(endpoint)
    got: list[tuple[int, float]] = []
    sub = agent.s.declare_subscriber(bus.key_pose("mas", 1), lambda s: got.append(
        (bus.decode(s.payload.to_bytes(), "pose").seq, time.monotonic())))
    try:
        for _ in range(100):             # until the agent's subscription has reached the server
            bridge.pose(1, 60.5, 120.5)
            if wait_for(lambda: got, timeout=0.05):
                break
        assert got, "no pose forwarded at all"
        sent: dict[int, float] = {}
        hold = threading.Event()

        def busy():                      # the server's own work holds its lock for a second
            with srv._lock:
                hold.set()
                time.sleep(1.0)

        t = threading.Thread(target=busy)
        t.start()
        assert hold.wait(2)
        for _ in range(20):
            seq = bridge.seq[("P", 1)] + 1
            sent[seq] = time.monotonic()
            bridge.pose(1, 60.5, 120.5)
            time.sleep(0.02)
        t.join()
        assert wait_for(lambda: all(s in dict(got) for s in sent), timeout=3), (sorted(sent), got)
        late = {s: round(dict(got)[s] - sent[s], 3) for s in sent}
        assert max(late.values()) < 0.3, late
        # ... and the server took them all once it was free.
        assert wait_for(lambda: srv.engine.step_count > 0)
    finally:
        sub.undeclare()
        bridge.close()
        agent.close()
