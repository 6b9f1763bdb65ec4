"""`epuck-mas report` on something that is not a run folder says so and exits 2."""
from cli_helpers import run_cli


def test_report_of_a_non_run_folder_is_a_clear_error(tmp_path):
    r = run_cli("report", str(tmp_path), timeout=60)
    assert r.returncode == 2
    assert str(tmp_path) in r.stderr and "Traceback" not in r.stderr


def test_report_of_a_run_folder_with_a_corrupt_run_json_fails_clearly(tmp_path):
    import os
    (tmp_path / "run.json").write_bytes(os.urandom(512))
    r = run_cli("report", str(tmp_path), timeout=60)
    assert r.returncode == 2
    assert "run.json is corrupt" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "report" / "final.png").exists()
