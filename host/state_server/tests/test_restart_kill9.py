"""No data lost on restart: a real server process killed with SIGKILL and restarted on the same
run folder serves the identical map (occupancy and visits), including the last observations."""
import signal
import time

import numpy as np
import pytest
from mas_protocol import bus

from zbus import Client, spawn_server, wait_for


def stable_map(c, timeout=5.0):
    """The map once two reads agree (poses stopped, nothing pending)."""
    prev = c.get_map()

    def settled():
        nonlocal prev
        time.sleep(0.4)             # longer than the pose timeout and several steps
        cur = c.get_map()
        same = (np.array_equal(cur.occupancy, prev.occupancy)
                and np.array_equal(cur.visits, prev.visits))
        prev = cur
        return cur if same else None
    return wait_for(settled, timeout=timeout, period=0.0)


@pytest.mark.slow
def test_kill9_and_restart_resume_the_identical_map(tmp_path, endpoint):
    conf = tmp_path / "server.toml"
    conf.write_text("[records]\ncheckpoint_every_steps = 7\nfsync = \"always\"\nreport_final = false\n"
                    "[server]\npose_timeout_s = 0.3\n")
    run = tmp_path / "run"
    args = ["--robots", "1,2", "--config", str(conf)]
    p = spawn_server(endpoint, run, *args)
    try:
        c = Client(endpoint)
        for k in range(15):
            c.pose(1, 20.0 + 3 * k, 30.0 + 5 * k)
            c.pose(2, 56.0, 75.0 - 0.25 * k)       # within IR reach of its hits below
            c.obs(2, (50.5 + k, 60.5), sensor=bus.SENSOR_PROX)
            wait_for(lambda: False, timeout=0.05)
        c.obs(1, (90.5, 150.5), sensor=bus.SENSOR_CAMERA)
        before = stable_map(c)
        assert before is not None and before.step > 5
        occ = bus.dequantise(before.occupancy)
        assert occ[90, 150] > 0.55 and occ[64, 60] > 0.55           # the last inputs are in
        c.close()
        p.send_signal(signal.SIGKILL)
        assert p.wait(timeout=10) == -signal.SIGKILL
        p = spawn_server(endpoint, run, *args)
        c = Client(endpoint)
        after = c.get_map()
        c.close()
        assert np.array_equal(after.occupancy, before.occupancy)
        assert np.array_equal(after.visits, before.visits)
        assert after.coverage_count == before.coverage_count
        assert after.explored_fraction == before.explored_fraction
        assert after.step >= before.step
    finally:
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=20) == 0
    events = (run / "events.jsonl").read_text().splitlines()
    assert len(events) == 2 and '"event": 1' in events[0] and '"event": 3' in events[1]
