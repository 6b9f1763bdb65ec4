"""The exploration benchmark's statistics helpers (tools/mas/bench/exploration.py): efficiency with
censored runs, the median's interval, and the time-saving ratio with its bootstrap interval."""
import importlib.util
import os

import numpy as np
import pytest

_PATH = os.path.join(os.path.dirname(__file__), "..", "bench", "exploration.py")
_spec = importlib.util.spec_from_file_location("exploration_bench", _PATH)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_efficiency_counts_a_censored_run_as_zero():
    assert bench.efficiency({"robots": 2, "completed": True, "time_to_complete_s": 649.0}) == pytest.approx(0.5)
    assert bench.efficiency({"robots": 2, "completed": False, "time_to_complete_s": None}) == 0.0
    assert bench.limit(4) == 486.8 and bench.limit(3) == 649.0


def test_median_interval_covers_the_median_and_degenerates_honestly():
    rng = np.random.default_rng(1)
    x = rng.normal(0.8, 0.05, 40)
    med, lo, hi = bench.median_ci(x)
    assert lo < med < hi and hi - lo < 0.1
    assert bench.median_ci([0.7, 0.7, 0.7]) == (0.7, None, None)
    with pytest.raises(ValueError):
        bench.median_ci([])


def test_time_saving_ratio_and_interval():
    rng = np.random.default_rng(2)
    base = rng.normal(400, 40, 30)
    tuned = rng.normal(300, 30, 30)
    g, lo, hi = bench.time_saving(base, tuned)
    assert g == pytest.approx(1 - tuned.mean() / base.mean())
    assert lo < g < hi and lo > 0.15 and hi < 0.35          # the true saving is 25 %
    same = rng.normal(400, 40, 30)
    _g, lo2, hi2 = bench.time_saving(base, same)
    assert lo2 < 0 < hi2                                      # no saving: the interval spans 0
    assert bench.time_saving([300, 300], [200]) == (pytest.approx(1 / 3), None, None)
    with pytest.raises(ValueError):
        bench.time_saving([], [1.0])


def test_runs_of_a_changed_preset_are_redone(tmp_path, monkeypatch):
    # Run files are keyed by the preset's name: when "default" changes, its old runs must not
    # be resumed as if they were today's; the thesis's stay.
    runs = tmp_path / "n1-layouts" / "runs"
    runs.mkdir(parents=True)
    (runs / "a.json").write_text('{"controller": "default"}')
    (runs / "b.json").write_text('{"controller": "thesis"}')
    prints = {"default": {"k": 1}, "thesis": {"k": 0}}
    monkeypatch.setattr(bench, "preset_fingerprint", lambda c: prints[c])
    assert bench.forget_changed_presets(str(tmp_path), ["thesis", "default"]) == ["thesis", "default"]
    assert not any(runs.iterdir())                      # no record yet: nothing is trusted
    (runs / "a.json").write_text('{"controller": "default"}')
    (runs / "b.json").write_text('{"controller": "thesis"}')
    assert bench.forget_changed_presets(str(tmp_path), ["thesis", "default"]) == []
    assert sorted(p.name for p in runs.iterdir()) == ["a.json", "b.json"]
    prints["default"] = {"k": 2}
    assert bench.forget_changed_presets(str(tmp_path), ["thesis", "default"]) == ["default"]
    assert sorted(p.name for p in runs.iterdir()) == ["b.json"]
    # Another simulator or controller build: every run is redone.
    assert bench.forget_changed_presets(str(tmp_path), ["thesis", "default"], code="other") == ["thesis", "default"]
    assert not any(runs.iterdir())


def test_preset_fingerprint_tells_the_presets_apart():
    d, t = bench.preset_fingerprint("default"), bench.preset_fingerprint("thesis")
    assert d != t and d["stuck"]["enabled"] is True and t["stuck"]["enabled"] is False
    assert d["planner"]["charge"]["q_max"] == t["planner"]["charge"]["q_max"]


def test_kept_controllers_survive_a_change_the_others_are_redone(tmp_path, monkeypatch):
    # --keep-runs thesis: a controller change that cannot touch the thesis preset keeps its runs
    # (benchmark() then re-runs a sample of them and stops unless they come out as stored).
    runs = tmp_path / "n1-layouts" / "runs"
    runs.mkdir(parents=True)
    prints = {"default": {"k": 1}, "thesis": {"k": 0}}
    monkeypatch.setattr(bench, "preset_fingerprint", lambda c: prints[c])
    assert bench.forget_changed_presets(str(tmp_path), ["thesis", "default"], code="a") == ["thesis", "default"]
    (runs / "a.json").write_text('{"controller": "default"}')
    (runs / "b.json").write_text('{"controller": "thesis"}')
    prints["thesis"] = {"k": 0, "new_setting_off": 0}
    assert bench.forget_changed_presets(str(tmp_path), ["thesis", "default"], code="b", keep=["thesis"]) == ["default"]
    assert sorted(p.name for p in runs.iterdir()) == ["b.json"]
    # A kept run that came out differently: its settings are unrecorded, so the next run redoes them.
    bench.unrecord_presets(str(tmp_path), ["thesis"])
    assert bench.forget_changed_presets(str(tmp_path), ["thesis", "default"], code="b") == ["thesis"]
    assert not any(runs.iterdir())


def test_a_kept_run_that_comes_out_differently_stops_the_benchmark(monkeypatch):
    import batch_sim.study as study
    job = type("J", (), {"key": "k1"})()
    monkeypatch.setattr(study, "finished_runs", lambda d: {"k1": {"key": "k1", "controller": "thesis", "t": 1.0}})
    monkeypatch.setattr(study, "jobs", lambda s, d: [job])
    monkeypatch.setattr(study, "run_job", lambda j: {"key": "k1", "controller": "thesis", "t": 1.0, "wall_s": 3})
    assert bench.verify_kept([(None, "d")], ["thesis"], 3)
    # A fresh run's explored curve holds tuples, the stored one (JSON) lists: the same run.
    monkeypatch.setattr(study, "finished_runs", lambda d: {"k1": {"key": "k1", "controller": "thesis", "t": 1.0,
                                                                   "explored_curve": [[0.0, 0.0], [1.0, 0.5]]}})
    monkeypatch.setattr(study, "run_job", lambda j: {"key": "k1", "controller": "thesis", "t": 1.0,
                                                     "explored_curve": [(0.0, 0.0), (1.0, 0.5)]})
    assert bench.verify_kept([(None, "d")], ["thesis"], 3)
    monkeypatch.setattr(study, "run_job", lambda j: {"key": "k1", "controller": "thesis", "t": 2.0})
    assert not bench.verify_kept([(None, "d")], ["thesis"], 3)


@pytest.mark.slow
def test_charge_sweep_over_robot_counts_pools_times_over_tstar_and_resumes(tmp_path, capsys):
    """Two robot counts, two charges (one tuned, one extreme), two seeds: a table per N, the
    saving per N and pooled over N on T/T*, per-N CSVs and the plot; a second call runs nothing."""
    import csv
    out, png = str(tmp_path / "charge"), str(tmp_path / "gain.png")
    argv = ["--charge-sweep", "--charge-robots", "4,5", "--charge-seeds", "2", "--charges", "0.5,10",
            "--controllers", "default", "--workers", "2", "--out", out, "--charge-plot", png]
    assert bench.main(argv) == 0
    text = capsys.readouterr().out
    assert "8 runs, 0 already done" in text
    for n in (4, 5):
        assert f"thesis arena, {n} robots, 2 seeds" in text
    times = {}
    for n in (4, 5):
        with open(os.path.join(out, f"charge-n{n}.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == 4 and {int(r["robots"]) for r in rows} == {n}
        for r in rows:
            t = float(r["time_to_complete_s"] or r["mission_time_s"])
            times.setdefault(float(r[bench.Q_KEY]) * 2, []).append(t / bench.tstar(n))
    pooled = 1 - np.mean(times[0.5]) / np.mean(times[10.0])
    line = next(x for x in text.splitlines() if x.startswith("- default, N = all, tuned vs extremes"))
    assert line.split(": ")[1].startswith(f"{pooled * 100:.0f} % saved"), line
    assert os.path.getsize(png) > 10_000
    assert bench.main(argv) == 0
    assert "8 runs, 8 already done (resumed), 0 to run" in capsys.readouterr().out


def test_phases_split_each_run_at_half_the_arena():
    curve = [(0.0, 0.0), (100.0, 0.3), (200.0, 0.5), (300.0, 0.6), (400.0, 0.75)]
    assert bench.time_to(curve, 0.5) == 200.0 and bench.time_to(curve, 0.8) is None
    tstar = bench.tstar(2)
    rows = [{"family": "maze", "robots": 2, "controller": "default", "completed": True, "time_to_complete_s": 400.0,
             "explored_curve": curve},
            {"family": "maze", "robots": 2, "controller": "default", "completed": False, "time_to_complete_s": None,
             "explored_curve": curve}]                 # censored: not in the medians
    lines = bench.phases(rows, ["default"])
    assert lines[2] == f"| maze | 1 | {200 / tstar:.2f} | {200 / tstar:.2f} | 0.50 |"
    assert bench.phases([], ["default"]) == []


def test_distance_split_factors_each_run_into_speed_over_path():
    v = bench.CRUISE_CM_S
    # N = 2, 400 s: driving at 90 % of cruise the whole time, 2 x 400 x 0.9 v; ideal path T1 x v.
    d = 2 * 400.0 * 0.9 * v
    rows = [{"family": "corridors", "robots": 2, "controller": "default", "completed": True,
             "time_to_complete_s": 400.0, "total_distance_cm": d},
            {"family": "corridors", "robots": 2, "controller": "default", "completed": False,
             "time_to_complete_s": None, "total_distance_cm": 5000.0}]     # censored: left out
    lines = bench.distance_split(rows, ["default"])
    speed, path, eff = 0.9, d / (bench.T1 * v), bench.tstar(2) / 400.0
    assert abs(speed / path - eff) < 1e-12                                  # the identity it prints
    assert lines[2] == f"| corridors | 1 | {speed:.2f} | {path:.2f} | {eff:.2f} |"
    assert abs(v - 2.576) < 0.001
    assert bench.distance_split([], ["default"]) == []


def test_intervals_do_not_depend_on_the_order_the_runs_finished_in():
    rng = np.random.default_rng(3)
    base, tuned = rng.normal(400, 40, 20), rng.normal(320, 30, 20)
    assert bench.time_saving(base, tuned) == bench.time_saving(base[::-1], rng.permutation(tuned))
    assert bench.median_ci(base) == bench.median_ci(rng.permutation(base))
