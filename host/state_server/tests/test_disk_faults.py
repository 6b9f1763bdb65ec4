"""Disk faults under a real server process: the run folder on a small tmpfs that fills up or
turns read-only mid-mission. The server keeps serving the bus, publishes an abort event saying
why (the agents stop their robots on it), writes metrics.json to the fallback folder it prints,
and exits with status 3. A read-only run folder at start is a clear error, exit 2."""
import json
import shutil
import subprocess
import sys
import time

import pytest
from mas_protocol import bus

import zbus
from smalldisk import fill, read_only, read_only_over, small_disk
from state_server.records import fallback_dir
from zbus import Client, wait_for

pytestmark = pytest.mark.timeout(240)

CONF = "[records]\nreport_final = false\nreport_every_steps = 0\nsnapshot_every_steps = 20\n"


def _start(tmp_path, endpoint, run):
    conf = tmp_path / "server.toml"
    conf.write_text(CONF)
    err = open(tmp_path / "server.stderr.log", "w")
    p = subprocess.Popen([sys.executable, "-m", "state_server", "--listen", endpoint, "--run-dir",
                          str(run), "--robots", "1", "--config", str(conf)],
                         stdout=subprocess.PIPE, stderr=err, text=True, env=zbus.env())
    err.close()
    assert p.stdout.readline().startswith("state_server ready")
    return p


def _fault_mission(tmp_path, endpoint, fault):
    with small_disk(tmp_path / "disk", "2m") as disk:
        run = disk / "run"
        p = _start(tmp_path, endpoint, run)
        c = Client(endpoint)
        events = []
        sub = c.s.declare_subscriber("mas/event", lambda s: events.append(bus.decode(s.payload.to_bytes())))
        try:
            for _ in range(30):                     # the mission runs and records
                c.pose(1, 60.0, 60.0)
                time.sleep(0.03)
            assert wait_for(lambda: (run / "series.csv").stat().st_size > 200, timeout=20)
            fault(disk)
            end = time.monotonic() + 60
            while p.poll() is None and time.monotonic() < end:
                c.pose(1, 60.0, 61.0)
                c.obs(1, (30.5, 30.5))
                time.sleep(0.03)
            rc = p.wait(timeout=60)
            out = p.stdout.read()
        finally:
            sub.undeclare()
            c.close()
            if p.poll() is None:
                p.kill()
        return rc, out, events, run


def _check_abort(rc, out, events, run, why):
    assert rc == 3, out
    aborts = [e for e in events if e.event == bus.EVENT_ABORT]
    assert aborts and why in aborts[0].reason, [e.reason for e in events]
    fb = fallback_dir(run) / "metrics.json"
    assert f"metrics written to {fb}" in out, out
    m = json.loads(fb.read_text())
    shutil.rmtree(fb.parent, ignore_errors=True)
    assert m["exit_reason"] == "disk_error" and why in m["recording"]["disk_error"]
    assert m["steps"] > 0


def test_disk_full_mid_mission_aborts_and_writes_metrics_to_the_fallback(tmp_path, endpoint):
    rc, out, events, run = _fault_mission(tmp_path, endpoint, fill)
    _check_abort(rc, out, events, run, "No space left on device")


def test_read_only_run_folder_mid_mission_aborts_and_writes_metrics_to_the_fallback(tmp_path, endpoint):
    # The snapshot folder turns read-only: the next snapshot (every 20 steps) fails with EROFS.
    rc, out, events, run = _fault_mission(tmp_path, endpoint, lambda d: read_only_over(d / "run" / "snapshots"))
    _check_abort(rc, out, events, run, "Read-only file system")


def test_read_only_run_folder_at_start_is_a_clear_error(tmp_path, endpoint):
    with small_disk(tmp_path / "disk", "1m") as disk:
        read_only(disk)
        r = subprocess.run([sys.executable, "-m", "state_server", "--listen", endpoint, "--run-dir",
                            str(disk / "run")], capture_output=True, text=True, env=zbus.env(), timeout=60)
    assert r.returncode == 2
    assert "cannot use the run folder" in r.stderr and "Read-only file system" in r.stderr
    assert "Traceback" not in r.stderr
