"""`epuck-mas sim` reports a component that cannot start with that component's own message and
exits non-zero, leaving nothing running."""
from cli_helpers import run_cli


def _sim(tmp_path, *args, **env):
    return run_cli("sim", "--run-dir", str(tmp_path / "run"), "--quiet", *args, timeout=180, **env)


def test_bad_world_file_names_the_key(tmp_path):
    world = tmp_path / "w.toml"
    world.write_text("[arena]\nwidth = 60.0\nlenght = 90.0\n")
    r = _sim(tmp_path, "--world", str(world))
    assert r.returncode != 0
    assert "lenght" in r.stderr


def test_robot_count_out_of_range(tmp_path):
    r = _sim(tmp_path, "--robots", "0")
    assert r.returncode == 2 and "--robots" in r.stderr


def test_missing_agent_binary_is_reported_by_the_component(tmp_path):
    empty_build = tmp_path / "nobuild"
    empty_build.mkdir()
    r = _sim(tmp_path, "--robots", "1", MAS_BUILD=str(empty_build))
    assert r.returncode == 1
    assert "agent_host_1: cannot start" in r.stderr


def test_component_that_exits_at_once_is_reported_with_its_own_error(tmp_path):
    import json
    from procs import wait_none_with
    bad = tmp_path / "agent.toml"
    bad.write_text("[link]\nbogus = 1\n")
    r = _sim(tmp_path, "--robots", "1", "--agent-config", str(bad))
    assert r.returncode == 1
    assert "agent_host_1 exited with status 2 before it was ready" in r.stderr
    assert "unknown key 'link.bogus'" in r.stderr and "not ready after" not in r.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["result"] == "failed to start" and "link.bogus" in summary["error"]
    assert wait_none_with(str(tmp_path / "run")) == []       # nothing left running


def test_read_only_run_dir_is_a_clear_error(tmp_path):
    import sys
    import os
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "host", "state_server", "tests"))
    from smalldisk import read_only, small_disk
    with small_disk(tmp_path / "disk", "1m") as disk:
        read_only(disk)
        r = run_cli("sim", "--run-dir", str(disk / "run"), "--quiet", timeout=60)
    assert r.returncode == 2
    assert f"cannot write the run folder {disk / 'run'}: Read-only file system" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_run_folder_that_holds_a_run_is_refused(tmp_path):
    # A new state server would resume the old run's journal (its map and coverage) and mix the
    # two runs' records: the tool refuses before starting anything.
    run = tmp_path / "run"
    (run / "journal").mkdir(parents=True)
    (run / "run.json").write_text("{}")
    r = _sim(tmp_path, "--robots", "1")
    assert r.returncode == 2
    assert f"the run folder {run} holds a run already" in r.stderr
    assert "Traceback" not in r.stderr
    assert sorted(p.name for p in run.iterdir()) == ["journal", "run.json"]   # untouched
