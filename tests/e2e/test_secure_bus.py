"""A whole simulated mission on the secure lab bus (docs/secure-bus.md): certificates and configs
made by `epuck-mas certs`, every component on mutual TLS with its own identity, the access rules
on the state server's session. The mission completes, while a hostile peer holding robot 2's
valid certificate keeps publishing abort events (one forged abort ended a run before), and a
peer without a certificate cannot join at all. That the same abort from an allowed identity does
end a run is checked in tests/interop/test_zenoh_tls.py (the tool's event reaches the server)."""
import json
import socket
import subprocess
import threading
import time

import pytest

from e2e_helpers import REPO, Mission, mas_command, mission_wall_budget

pytestmark = [pytest.mark.slow, pytest.mark.timeout(mission_wall_budget() + 120)]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_secure_mission_completes_and_a_forged_abort_does_not_end_it(tmp_path, mas_env):
    import zenoh
    from mas_protocol import bus
    from mas_protocol.clock import MissionClock

    certs = tmp_path / "lab-certs"
    r = subprocess.run(mas_command("certs", "--out", str(certs), "--robots", "1,2", "--port", str(_port()),
                                   "--listen-host", "127.0.0.1"),
                       cwd=REPO, env=mas_env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    run = tmp_path / "run"
    # A lower completion than the other mission tests (0.55): the run only has to outlast the
    # forged aborts, and this keeps the test short.
    mission = Mission(run, mas_env, "--zenoh-config", str(certs), "--completion", "0.4")
    stop = threading.Event()
    sent = []
    hostile = None
    try:
        mission.wait_running()
        # Every component runs with its own config (its certificate), none on a plain endpoint.
        for name in ("state_server", "tracking_bridge", "agent_host_1", "agent_host_2"):
            log = (run / "logs" / f"{name}.log").read_text(errors="replace")
            assert "Traceback" not in log, log[-2000:]
        pids = json.loads((run / "pids.json").read_text())
        for name in ("tracking_bridge", "agent_host_1", "agent_host_2"):
            cmdline = open(f"/proc/{pids[name]}/cmdline", "rb").read().split(b"\0")
            assert str(certs / f"{name}.json5").encode() in cmdline and b"--connect" not in cmdline, (name, cmdline)

        # A peer without a certificate is refused outright.
        cfg = json.loads((certs / "agent_host_2.json5").read_text().split("\n", 1)[1])
        tls = cfg["transport"]["link"]["tls"]
        del tls["connect_private_key"], tls["connect_certificate"]
        tls["enable_mtls"] = False
        (tmp_path / "no-cert.json5").write_text(json.dumps(cfg))
        with pytest.raises(zenoh.ZError):
            zenoh.open(zenoh.Config.from_file(str(tmp_path / "no-cert.json5")))

        # A hostile peer with robot 2's valid certificate forges aborts for the rest of the run.
        hostile = zenoh.open(zenoh.Config.from_file(str(certs / "agent_host_2.json5")))

        def forge():
            while not stop.is_set():
                abort = bus.Event(0xFFFF, len(sent), MissionClock().now(), 1.0, 0.0, bus.EVENT_ABORT, "forged abort")
                hostile.put("mas/event", abort.encode())
                sent.append(1)
                stop.wait(0.5)
        threading.Thread(target=forge, daemon=True).start()
        rc, out = mission.finish()
    finally:
        stop.set()
        if mission.proc.poll() is None:
            mission.proc.kill()
        if hostile is not None:
            hostile.close()
    assert len(sent) >= 3, "the hostile peer had no time to publish"
    assert rc == 0, out[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["result"] == "completed", summary
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["explored_fraction"] >= 0.4
    events = (run / "events.jsonl").read_text()
    assert "forged abort" not in events
