"""`epuck-mas certs` / `zenoh-configs` and how the tool hands the Zenoh configs to the components:
one file shared by all, or a folder with one per component; a bad or missing one is refused
before anything starts, naming the component and the file. (The rules themselves are exercised
over real sessions in tests/interop/test_zenoh_tls.py.)"""
import json
import os
import stat
from types import SimpleNamespace

import pytest

from cli_helpers import run_cli
from mas_cli import components, secure


def _certs(tmp_path, robots="1,2", *extra):
    out = tmp_path / "certs"
    r = run_cli("certs", "--out", str(out), "--robots", robots, *extra)
    assert r.returncode == 0, r.stderr
    return out


def _json5(path):
    return json.loads(path.read_text().split("\n", 1)[1])       # after the // header line


def test_certs_makes_one_identity_and_config_per_component(tmp_path):
    from cryptography import x509
    from cryptography.x509.oid import NameOID
    import zenoh
    out = _certs(tmp_path, "1,2", "--server-host", "lab-server.local", "--server-host", "192.0.2.20", "--port", "7450")
    ca = x509.load_pem_x509_certificate((out / "ca.pem").read_bytes())
    expected = {"state_server": "state-server", "tracking_bridge": "tracking-bridge", "epuck-mas": "epuck-mas",
                "viewer": "viewer", "agent_host_1": "agent-host-1", "agent_host_2": "agent-host-2"}
    for comp, cn in expected.items():
        cert = x509.load_pem_x509_certificate((out / f"{comp}.pem").read_bytes())
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == cn
        cert.verify_directly_issued_by(ca)
        assert stat.S_IMODE(os.stat(out / f"{comp}.key").st_mode) == 0o600
        zenoh.Config.from_file(str(out / f"{comp}.json5"))          # Zenoh accepts every config
        cfg = _json5(out / f"{comp}.json5")
        tls = cfg["transport"]["link"]["tls"]
        assert tls["enable_mtls"] is True and tls["root_ca_certificate"] == str(out / "ca.pem")
        if comp == "state_server":
            assert cfg["listen"]["endpoints"] == ["tls/0.0.0.0:7450"]
            assert tls["listen_certificate"] == str(out / "state_server.pem")
            assert cfg["access_control"]["default_permission"] == "deny"
        else:
            assert cfg["mode"] == "client" and cfg["connect"]["endpoints"] == ["tls/lab-server.local:7450"]
            assert tls["connect_certificate"] == str(out / f"{comp}.pem")
    assert stat.S_IMODE(os.stat(out / "ca.key").st_mode) == 0o600
    san = x509.load_pem_x509_certificate((out / "state_server.pem").read_bytes()).extensions.get_extension_for_class(
        x509.SubjectAlternativeName).value
    assert "lab-server.local" in san.get_values_for_type(x509.DNSName)
    assert [str(a) for a in san.get_values_for_type(x509.IPAddress)] == ["192.0.2.20", "127.0.0.1"]


def test_access_rules_grant_each_robot_only_its_own_keys():
    acl = secure.access_control([1, 2], prefix="lab")
    rules = {r["id"]: r for r in acl["rules"]}
    by_subject = {p["subjects"][0]: p["rules"] for p in acl["policies"]}
    assert {s["id"]: s["cert_common_names"] for s in acl["subjects"]}["agent_2"] == ["agent-host-2"]
    ingress_puts = [k for rid in by_subject["agent_2"] for k in rules[rid]["key_exprs"]
                    if rules[rid]["messages"] == ["put"] and rules[rid]["flows"] == ["ingress"]]
    assert sorted(ingress_puts) == ["lab/event/agent/2", "lab/heartbeat/agent/2", "lab/obs/2", "lab/telemetry/2"]
    # Observation acknowledgements: nobody may put one (only the state server's own session
    # does), and robot 2's host is sent only its own.
    assert not [k for r in acl["rules"] for k in r["key_exprs"]
                if "/ack/" in k and r["messages"] == ["put"] and r["flows"] == ["ingress"]]
    egress_acks = [k for rid in by_subject["agent_2"] for k in rules[rid]["key_exprs"]
                   if "/ack/" in k and rules[rid]["messages"] == ["put"] and rules[rid]["flows"] == ["egress"]]
    assert egress_acks == ["lab/ack/obs/2"]
    for rid in {r for rs in by_subject.values() for r in rs}:
        assert rid in rules                                   # every policy names existing rules
    assert all(r["permission"] == "allow" for r in acl["rules"])


def test_certs_refuses_to_replace_a_ca_and_bad_robot_lists(tmp_path):
    out = _certs(tmp_path)
    r = run_cli("certs", "--out", str(out), "--robots", "1,2")
    assert r.returncode == 2 and "already holds a CA" in r.stderr
    for bad in ("1,x", "1,1", "70000", ""):
        r = run_cli("certs", "--out", str(tmp_path / "other"), "--robots", bad)
        assert r.returncode == 2 and "--robots" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_zenoh_configs_rewrites_for_another_host_and_names_missing_certificates(tmp_path):
    out = _certs(tmp_path)
    r = run_cli("zenoh-configs", str(out), "--robots", "1,2", "--server-host", "10.0.0.5", "--port", "9000")
    assert r.returncode == 0, r.stderr
    assert _json5(out / "agent_host_1.json5")["connect"]["endpoints"] == ["tls/10.0.0.5:9000"]
    r = run_cli("zenoh-configs", str(out), "--robots", "1,2,3")
    assert r.returncode == 2 and "agent_host_3.pem" in r.stderr


def test_every_component_gets_its_own_config_and_no_plain_endpoint(tmp_path):
    out = tmp_path / "certs"
    args = SimpleNamespace(prefix="mas", agent_config=None, controller=None, cell_charge=None, agent_charge=None,
                           exponent=None, no_camera=False, prox_gap_ms=None, time_scale=1.0, world=None, robots=1,
                           seed=1, completion=0.5, time_limit=10.0)
    env = {}
    out.mkdir()
    argv_of = {
        "tracking_bridge": components.tracking_bridge(args, str(tmp_path), "tcp/127.0.0.1:1", ("127.0.0.1", 2),
                                                      {1: "epuck1"}, env, (60, 90),
                                                      zenoh_config=secure.config_for(str(out), "tracking_bridge")).argv,
        "agent_host_1": components.agent_host(args, str(tmp_path), "tcp/127.0.0.1:1", 1, "/dev/null", env,
                                              zenoh_config=secure.config_for(str(out), "agent_host_1")).argv,
    }
    for name, argv in argv_of.items():
        assert argv[argv.index("--zenoh-config") + 1] == str(out / f"{name}.json5")
        assert "--connect" not in argv
    # One file: every component shares it.
    assert secure.config_for(str(tmp_path / "zenoh.json5"), "agent_host_3") == str(tmp_path / "zenoh.json5")
    assert secure.config_for(None, "agent_host_3") is None


@pytest.mark.parametrize("damage,msg", [
    ("break", "zenoh config of agent_host_2: {path} is not a valid Zenoh config"),
    ("remove", "zenoh config of agent_host_2: file not found: {path}"),
])
def test_sim_refuses_a_bad_component_config_before_start(tmp_path, damage, msg):
    out = _certs(tmp_path)
    path = out / "agent_host_2.json5"
    if damage == "break":
        path.write_text('{ mode: "client", connect: { endpoints: [ }')
    else:
        path.unlink()
    run = tmp_path / "run"
    r = run_cli("sim", "--robots", "2", "--time-scale", "1", "--zenoh-config", str(out), "--run-dir", str(run))
    assert r.returncode == 2, r.stderr
    assert msg.format(path=path) in r.stderr and "Traceback" not in r.stderr
    assert not run.exists()                                      # nothing started


def test_lab_file_with_a_config_folder_is_checked_per_robot(tmp_path):
    out = _certs(tmp_path, "1")
    lab = tmp_path / "lab.toml"
    body = f'[mocap]\nsource = "vrpn://b@h"\n[zenoh]\nconfig = "{out}"\n'
    lab.write_text(body + '[[robots]]\nid = 1\ndevice = "/dev/null"\n')
    assert components.load_lab_file(str(lab))["zenoh"]["config"] == str(out)
    lab.write_text(body + '[[robots]]\nid = 1\ndevice = "/dev/null"\n[[robots]]\nid = 2\ndevice = "/dev/null"\n')
    with pytest.raises(ValueError, match="zenoh config of agent_host_2: file not found"):
        components.load_lab_file(str(lab))
    lab.write_text(f'[mocap]\nsource = "vrpn://b@h"\n[zenoh]\nconfig = "{out}"\nendpoint = "tcp/127.0.0.1:7447"\n'
                   '[[robots]]\nid = 1\ndevice = "/dev/null"\n')
    with pytest.raises(ValueError, match="give one"):
        components.load_lab_file(str(lab))


def test_each_executable_names_a_bad_config_file_at_start(tmp_path):
    """Run by hand (not through the tool), each component refuses a bad Zenoh config at once,
    naming the file; the agent host before it opens the robot's link."""
    import subprocess
    import sys
    bad = tmp_path / "bad.json5"
    bad.write_text('{ mode: "client", connect: { endpoints: [ }')
    runs = {
        "agent_host": [components.agent_binary(), "--robot-id", "2", "--device", str(tmp_path / "no-robot"),
                       "--zenoh-config", str(bad)],
        "state_server": [sys.executable, "-m", "state_server", "--run-dir", str(tmp_path / "ss"),
                         "--zenoh-config", str(bad)],
        "tracking_bridge": [sys.executable, "-m", "tracking_bridge", "--zenoh-config", str(bad),
                            "--source", "vrpn://epuck1@127.0.0.1:1", "--body", "epuck1=1"],
    }
    for name, argv in runs.items():
        r = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        assert r.returncode != 0, (name, r.stdout, r.stderr)
        assert str(bad) in r.stderr and "Traceback" not in r.stderr, (name, r.stderr)
        if name == "agent_host":
            assert r.returncode == 2 and "agent_host 2: bus.zenoh_config" in r.stderr, r.stderr
            assert "no-robot" not in r.stderr            # refused before the robot's link


def test_sim_refuses_rules_made_for_another_prefix(tmp_path):
    out = _certs(tmp_path)                                       # rules for the prefix mas
    run = tmp_path / "run"
    r = run_cli("sim", "--robots", "2", "--time-scale", "1", "--prefix", "lab2", "--zenoh-config", str(out),
                "--run-dir", str(run))
    assert r.returncode == 2, r.stderr
    assert "not the prefix 'lab2'" in r.stderr and "zenoh-configs --prefix lab2" in r.stderr, r.stderr
    assert not run.exists()


def test_a_shared_file_that_listens_on_a_fixed_endpoint_is_refused(tmp_path):
    """Given to every component, it would make each listen on the same endpoint; a shared file
    that only connects (clients of a router) is fine."""
    listens = tmp_path / "listens.json5"
    listens.write_text('{ mode: "peer", listen: { endpoints: ["tcp/127.0.0.1:7447"] } }')
    with pytest.raises(ValueError, match="listens on tcp/127.0.0.1:7447: each would listen there"):
        secure.check_configs(str(listens), [1, 2])
    client = tmp_path / "client.json5"
    client.write_text('{ mode: "client", connect: { endpoints: ["tcp/192.0.2.5:7447"] } }')
    secure.check_configs(str(client), [1, 2])
