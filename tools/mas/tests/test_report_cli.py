"""`epuck-mas report` on something that is not a run folder says so and exits 2."""
import os
import subprocess
import sys

from mas_cli import components


def test_report_of_a_non_run_folder_is_a_clear_error(tmp_path):
    env = dict(os.environ)
    pkg = os.path.dirname(os.path.dirname(components.__file__))
    env["PYTHONPATH"] = os.pathsep.join([pkg, env.get("PYTHONPATH", "")])
    r = subprocess.run([sys.executable, "-m", "mas_cli", "report", str(tmp_path)], capture_output=True,
                       text=True, env=env, timeout=60)
    assert r.returncode == 2
    assert str(tmp_path) in r.stderr and "Traceback" not in r.stderr
