"""End to end: VrpnServer -> `python -m tracking_bridge` process -> real Zenoh session ->
decoded bus.Pose values; the process prints its ready line and exits cleanly on SIGINT and
SIGTERM."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from hil_stub.mocap import VrpnServer
from mas_protocol import bus, zsession
from tb_helpers import REPO, wait_for


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM])
def test_vrpn_to_bus_through_the_cli(endpoint, stop_signal):
    rendezvous = zsession.open_rendezvous(endpoint)
    got, lock = [], threading.Lock()

    def on_pose(sample):
        with lock:
            got.append(bus.decode(bytes(sample.payload.to_bytes()), expect="pose"))

    sub = rendezvous.declare_subscriber("e2e/pose/3", on_pose)
    server = VrpnServer(port=0).start()
    server.add_tracker("Rigid Body 1")
    stop = threading.Event()
    phi = 2.0  # 0.3 rad roll on top: the heading must still come out as 2.0

    def stream():
        q_yaw = (0.0, math.sin(phi / 2), 0.0, math.cos(phi / 2))
        s, c = math.sin(0.15), math.cos(0.15)
        q = (q_yaw[3] * s, q_yaw[1] * c, -q_yaw[1] * s, q_yaw[3] * c)
        while not stop.is_set():
            server.report("Rigid Body 1", ((40 - 60) / 100, 0.03, -(180 - 120) / 100), q)
            time.sleep(0.01)

    feeder = threading.Thread(target=stream, daemon=True)
    feeder.start()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO / "host" / "tracking_bridge"), str(REPO / "protocol" / "python"),
         os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "tracking_bridge", "--source", f"vrpn://Rigid Body 1@127.0.0.1:{server.port}",
         "--body", "Rigid Body 1=3", "--connect", endpoint, "--preset", "sim", "--arena", "120x240",
         "--bus-prefix", "e2e"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        assert line.strip() == "tracking_bridge ready", proc.stderr.read() if proc.poll() is not None else line
        assert wait_for(lambda: len(got) >= 20, timeout=60)      # generous: a busy machine
        proc.send_signal(stop_signal)
        assert proc.wait(timeout=60) == 0
    finally:
        stop.set()
        feeder.join()
        if proc.poll() is None:
            proc.kill()
        server.stop()
        sub.undeclare()
        rendezvous.close()
    p = got[-1]
    assert (p.robot_id, p.tracking_valid) == (3, True)
    assert (p.x, p.z) == pytest.approx((40, 180), abs=1e-4)
    assert p.heading == pytest.approx(phi, abs=1e-6)
    assert p.stamp == pytest.approx(time.time(), abs=15)
    assert [q.seq for q in got] == sorted(q.seq for q in got)
