"""The command line end to end: ready line, completion event and exit with --exit-on-complete,
time-limit abort, metrics.json from telemetry, bad configuration exit status."""
import json
import subprocess
import sys
import time

from mas_protocol import bus

import zbus
from zbus import Client, spawn_server

SMALL = "[arena]\nwidth_cm = 20.0\nlength_cm = 20.0\n[records]\nreport_every_steps = 0\n"
NO_REPORT = SMALL + "report_final = false\n"


def run_until_exit(p, c, timeout=20.0):
    end = time.monotonic() + timeout
    while p.poll() is None and time.monotonic() < end:
        c.pose(1, 10.0, 10.0)
        c.telemetry(1, 100.0, 97.0, prox=4, image=1)
        time.sleep(0.02)
    return p.wait(timeout=15)


def test_exit_on_complete_writes_metrics(tmp_path, endpoint):
    conf = tmp_path / "small.toml"
    conf.write_text(SMALL)
    run = tmp_path / "run"
    # 13 x 13 footprint of 400 cells = 42 % > 30 %; ten float64 steps of -0.01 from 0.5 give
    # 0.39999999999999997 < 0.4, so it is explored after step 10 (as in MATLAB).
    p = spawn_server(endpoint, run, "--config", str(conf), "--completion", "0.3", "--robots", "1",
                     "--exit-on-complete", extra_env={"MAS_TIME_SCALE": "4"})
    c = Client(endpoint)
    try:
        assert run_until_exit(p, c) == 0
    finally:
        c.close()
    assert "stopped: complete" in p.stdout.read()
    m = json.loads((run / "metrics.json").read_text())
    assert m["completed"] and m["completed_step"] == 10
    assert 0.8 <= m["time_to_complete_s"] < 2.0                 # step 1 at start, step 10 0.9 mission s later
    r = m["robots"]["1"]
    assert r["wheel_ratio_lr"] == 100.0 / 97.0 and r["prox_detections"] == 4
    assert m["total"]["distance_cm"] == 98.5
    kinds = [json.loads(line)["event"] for line in (run / "events.jsonl").read_text().splitlines()]
    assert kinds == [bus.EVENT_START, bus.EVENT_COMPLETE]
    assert (run / "report" / "final.png").exists() and (run / "bus.mcap").exists()


def test_time_limit_aborts(tmp_path, endpoint):
    conf = tmp_path / "small.toml"
    conf.write_text(NO_REPORT)
    run = tmp_path / "run"
    p = spawn_server(endpoint, run, "--config", str(conf), "--time-limit", "1.0",
                     extra_env={"MAS_TIME_SCALE": "4"})
    c = Client(endpoint)
    try:
        assert run_until_exit(p, c) == 0
    finally:
        c.close()
    m = json.loads((run / "metrics.json").read_text())
    assert not m["completed"] and m["exit_reason"] == "time_limit"
    last = json.loads((run / "events.jsonl").read_text().splitlines()[-1])
    assert last["event"] == bus.EVENT_ABORT and "time limit" in last["reason"]


def test_bad_config_exits_2_naming_the_key(tmp_path):
    conf = tmp_path / "bad.toml"
    conf.write_text("[fill]\nevery = 3\n")
    out = subprocess.run([sys.executable, "-m", "state_server", "--config", str(conf)],
                         capture_output=True, text=True, env=zbus.env(), timeout=30)
    assert out.returncode == 2 and "fill.every" in out.stderr


def test_resuming_with_a_different_arena_is_a_clear_error(tmp_path, endpoint):
    run = tmp_path / "run"
    full = tmp_path / "full.toml"
    full.write_text("[records]\nreport_final = false\n")
    p = spawn_server(endpoint, run, "--config", str(full))
    p.terminate()
    assert p.wait(timeout=20) == 0
    conf = tmp_path / "small.toml"
    conf.write_text(NO_REPORT)
    out = subprocess.run([sys.executable, "-m", "state_server", "--listen", endpoint, "--run-dir",
                          str(run), "--config", str(conf)], capture_output=True, text=True,
                         env=zbus.env(), timeout=30)
    assert out.returncode == 2 and "cannot resume" in out.stderr and "20 x 20" in out.stderr


def test_zenoh_config_file_replaces_listen(tmp_path, endpoint):
    zconf = tmp_path / "zenoh.json5"
    zconf.write_text('{ mode: "peer", listen: { endpoints: ["%s"] },\n'
                     '  scouting: { multicast: { enabled: false } } }\n' % endpoint)
    conf = tmp_path / "c.toml"
    conf.write_text("[records]\nreport_final = false\n")
    p = subprocess.Popen([sys.executable, "-m", "state_server", "--zenoh-config", str(zconf),
                          "--config", str(conf), "--run-dir", str(tmp_path / "run")],
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=zbus.env())
    try:
        assert p.stdout.readline().strip() == f"state_server ready {zconf}"
        c = Client(endpoint)
        assert c.get_map().rows == 120
        c.close()
    finally:
        p.terminate()
        assert p.wait(timeout=20) == 0
