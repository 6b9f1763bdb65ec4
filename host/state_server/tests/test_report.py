"""Reports: the Figure-21 metrics screen and explored-cells plot regenerated from a run folder,
by function and by `python -m state_server report RUN_DIR`."""
import subprocess
import sys

import numpy as np

from state_server import report
from state_server.engine import MapEngine
from state_server.records import RunRecords
from state_server.update import SENSOR_PROX

import zbus


def make_run(tmp_path, cfg):
    rec = RunRecords(tmp_path / "run")
    rec.write_config(cfg, {})
    e = MapEngine(cfg)
    for k in range(30):
        poses = [(1, 20.0 + k, 30.0 + 2 * k), (2, 100.0 - k, 200.0 - k)]
        e.queue_observation(1, [(SENSOR_PROX, 25.0 + k, 40.0)])
        r = e.step(poses=poses)
        rec.step(r, k * 0.1, k * 0.1, [(rid, x, z, 0.0) for rid, x, z in poses])
    rec.snapshot(e, 3.0)
    rec.close()
    return rec.dir, e


def is_png(path):
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_regenerate_from_run_folder(tmp_path, cfg):
    run, e = make_run(tmp_path, cfg)
    series = report.load_series(run)
    assert series["step"].tolist() == list(range(1, 31))
    assert series["explored"][-1] == e.explored
    traj = report.load_trajectories(run)
    assert sorted(traj) == [1, 2] and traj[1].shape == (30, 3)
    paths = report.regenerate(run)
    assert [p.name for p in paths] == ["final.png", "final-explored.png"]
    assert all(is_png(p) for p in paths)


def test_series_rows_repeated_after_a_restart_are_deduplicated(tmp_path, cfg):
    run, _ = make_run(tmp_path, cfg)
    with open(run / "series.csv", "a") as f:
        f.write("30,3.0,3.0,999,0.5,0,0.5,0.5,1,\n")
    s = report.load_series(run)
    assert len(s["step"]) == 30 and s["explored"][-1] == 999


def test_cli_report(tmp_path, cfg):
    run, _ = make_run(tmp_path, cfg)
    out = subprocess.run([sys.executable, "-m", "state_server", "report", str(run), "--name", "again"],
                         capture_output=True, text=True, env=zbus.env(), timeout=60)
    assert out.returncode == 0, out.stderr
    assert is_png(run / "report" / "again.png")
    bad = subprocess.run([sys.executable, "-m", "state_server", "report", str(tmp_path / "nope")],
                         capture_output=True, text=True, env=zbus.env(), timeout=60)
    assert bad.returncode == 2 and "not found" in bad.stderr


def test_truncated_snapshot_after_a_kill_is_skipped_with_a_counted_warning(tmp_path, cfg, caplog):
    """What broke: report regeneration logged an EOFError on a half-written snapshot."""
    run, _ = make_run(tmp_path, cfg)
    good = sorted((run / "snapshots").glob("map-*.npz"))[-1]
    data = good.read_bytes()
    (run / "snapshots" / "map-999998.npz").write_bytes(data[: len(data) // 2])
    (run / "snapshots" / "map-999999.npz").write_bytes(b"")
    with caplog.at_level("WARNING", logger="state_server"):
        snap = report.latest_snapshot(run)
        paths = report.regenerate(run, "after-kill")
    assert snap is not None and int(snap["step"]) == 30
    assert "skipped 2 unreadable map snapshot(s)" in caplog.text
    assert paths and all(is_png(p) for p in paths)


def test_snapshot_is_written_aside_and_renamed(tmp_path, cfg):
    rec = RunRecords(tmp_path / "run")
    (rec.dir / "snapshots" / ".map-000100.npz.part").write_bytes(b"half")   # a killed writer's
    rec2 = RunRecords(tmp_path / "run")
    path = rec2.snapshot(MapEngine(cfg), 1.0)
    assert sorted(p.name for p in (rec2.dir / "snapshots").iterdir()) == [path.name]
    assert report.latest_snapshot(rec2.dir)["p"].shape == (120, 240)
    rec.close()
    rec2.close()
