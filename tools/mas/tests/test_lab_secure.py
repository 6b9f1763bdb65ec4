"""`epuck-mas lab` on the secure bus, against the HIL: with `[zenoh] config` naming a folder made
by `epuck-mas certs`, every component (state server, tracking bridge, agent host, the tool's own
session) joins with its own certificate and the mission runs: poses reach the state server
through the bridge and the robot drives. Before, only the state server got the config, the bridge
could not connect and the mission never started. The agent host's escape events, forced here by
a stuck rule no robot can meet, go on its own key (mas/event/agent/1), which the rules let it
publish, and reach the state server's events.jsonl: before that key they were refused."""
import json

import pytest

from cli_helpers import run_cli
from test_lab import _Hil


@pytest.fixture(scope="module")
def hil(tmp_path_factory):
    h = _Hil(tmp_path_factory.mktemp("lab_secure_hil"))
    yield h
    h.stop()


@pytest.mark.slow
def test_lab_mission_runs_with_every_component_on_its_own_certificate(hil, tmp_path):
    certs = tmp_path / "lab-certs"
    from mas_cli import components
    r = run_cli("certs", "--out", str(certs), "--robots", "1", "--port", str(components.free_port()),
                "--listen-host", "127.0.0.1")
    assert r.returncode == 0, r.stderr
    lab = hil.lab_file(tmp_path)
    lab.write_text(lab.read_text().replace("[[robots]]", f'[zenoh]\nconfig = "{certs}"\n\n[[robots]]'))
    stuck = tmp_path / "stuck.toml"        # "stuck" after 2 s whatever it does: it escapes at once
    stuck.write_text("[stuck]\nwindow_s = 2.0\nmin_new_cells = 4000000\n")
    run = tmp_path / "run"
    r = run_cli("lab", str(lab), "--run-dir", str(run), "--time-limit", "12", "--no-camera", "--quiet",
                "--agent-config", str(stuck), timeout=180)
    assert (run / "summary.json").exists(), (r.returncode, r.stdout, r.stderr)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"].startswith("aborted: time limit"), (summary, r.stdout, r.stderr)    # ran to the end
    assert "Traceback" not in r.stderr
    logs = run / "logs"
    assert f"state_server ready {certs / 'state_server.json5'}" in (logs / "state_server.log").read_text()
    assert f"config {certs / 'agent_host_1.json5'}" in (logs / "agent_host_1.log").read_text()
    events = (run / "events.jsonl").read_text()
    assert "first pose from robot 1" in events            # bridge -> state server on the secure bus
    escapes = [e for e in map(json.loads, events.splitlines()) if e["event"] == 5]
    assert escapes and all(e["source"] == "bus" and e["robot_id"] == 1 for e in escapes), events
    assert "no_new_cells" in escapes[0]["reason"], escapes
    assert summary["metrics"]["robots"]["1"]["distance_cm"] > 1.0, summary["metrics"]   # the robot drove
