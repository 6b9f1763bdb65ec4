"""Ctrl-C or SIGTERM at the first moment a mission is up (the tool has just written pids.json
and is opening its own bus session) stops the mission: the run folder says it was interrupted,
and nothing is left running."""
import json
import signal
import subprocess
import sys
import time

import pytest

from cli_helpers import REPO, SMALL_WORLD, cli_env
from procs import wait_none_with


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_as_the_mission_starts_stops_it(tmp_path, sig):
    run_dir = tmp_path / "run"
    argv = [sys.executable, "-m", "mas_cli", "sim", "--robots", "1", "--world", SMALL_WORLD, "--time-scale", "1",
            "--time-limit", "600", "--run-dir", str(run_dir), "--quiet"]
    proc = subprocess.Popen(argv, cwd=REPO, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        end = time.monotonic() + 120
        while not (run_dir / "pids.json").exists():
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < end, "no pids.json"
            time.sleep(0.005)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert (run_dir / "summary.json").exists(), out
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["result"] == "interrupted (Ctrl-C)", out
    assert proc.returncode == 1 and "Traceback" not in out, out
    assert wait_none_with(str(run_dir)) == []
