"""Replay of recorded poses: original timing, faster with ?speed=N, malformed rows counted, and
the recorder's files replay to the same samples."""
from __future__ import annotations

import time

import pytest
from tb_helpers import wait_for

from tracking_bridge.sources import RawPose, open_sources
from tracking_bridge.sources.replay import COLUMNS, Recorder


def _write(path, rows):
    with open(path, "w") as f:
        f.write(",".join(COLUMNS) + "\n")
        for r in rows:
            f.write(",".join(map(str, r)) + "\n")


def _play(url, rejects, n):
    (src,) = open_sources([url], rejects)
    got = []
    start = time.monotonic()
    src.start(got.extend)
    try:
        assert wait_for(lambda: len(got) == n and src.finished.is_set(), timeout=5)
    finally:
        src.stop()
    return [p.recv_time - start for p in got], got


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_timing(tmp_path, rejects, speed):
    f = tmp_path / "poses.csv"
    _write(f, [(1000.0 + k * 0.1, "Rigid Body 1", "", 0.1 * k, 0, 0, 0, 0, 0, 1, 1) for k in range(5)])
    times, got = _play(f"replay://{f}?speed={speed}", rejects, 5)
    for k, t in enumerate(times):  # never early; late only by scheduling delay
        assert -0.005 <= t - k * 0.1 / speed <= 0.08
    assert [p.source_time for p in got] == pytest.approx([1000.0 + k * 0.1 for k in range(5)])
    assert got[2].name == "Rigid Body 1" and got[2].pos[0] == pytest.approx(0.2)


def test_bad_rows_are_counted(tmp_path, rejects):
    f = tmp_path / "poses.csv"
    _write(f, [(1.0, "A", 3, 0, 0, 0, 0, 0, 0, 1, 1), ("x", "A", "", 0, 0, 0, 0, 0, 0, 1, 1),
               (0.5, "A", "", 0, 0, 0, 0, 0, 0, 1, 1), (1.1, "A", "", "nan?", 0, 0, 0, 0, 0, 1, 1),
               (1.2, "A", "", 0, 0, 0, 0, 0, 0, 1, 0)])
    _, got = _play(f"replay://{f}?speed=10", rejects, 2)
    assert rejects.counts["bad_row"] == 3
    assert (got[0].body_id, got[0].valid, got[1].valid) == (3, True, False)


def test_recorder_round_trip(tmp_path, rejects):
    f = tmp_path / "rec.csv"
    rec = Recorder(str(f))
    samples = [RawPose("Rigid Body 1", None, (0.1, 0.2, 0.3), (0, 0.6, 0, 0.8), True, 5.25, 0.0),
               RawPose(None, 4, (1e-7, 2.0, -3.5), (0.5, 0.5, 0.5, 0.5), False, 5.5, 0.0)]
    for s in samples:
        rec.write(s)
    rec.close()
    _, got = _play(f"replay://{f}?speed=20", rejects, 2)
    assert [(p.name, p.body_id, p.pos, p.quat, p.valid, p.source_time) for p in got] == \
        [(s.name, s.body_id, s.pos, s.quat, s.valid, s.source_time) for s in samples]
