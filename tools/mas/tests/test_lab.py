"""`epuck-mas lab`: the lab file is validated and nothing starts when a robot's device is missing."""
import pytest

from cli_helpers import run_cli
from mas_cli import components

LAB = """
[mocap]
source = "vrpn://epuck1@127.0.0.1:{port}"
preset = "motive-yup"

[[robots]]
id = 1
device = "{device}"
"""


def _run(tmp_path, text):
    lab = tmp_path / "lab.toml"
    lab.write_text(text)
    return run_cli("lab", str(lab), "--run-dir", str(tmp_path / "run"), timeout=60)


def test_lab_refuses_to_start_when_a_device_is_missing(tmp_path):
    missing = tmp_path / "no-such-rfcomm"
    r = _run(tmp_path, LAB.format(port=components.free_port(), device=missing))
    assert r.returncode != 0
    assert f"serial device {missing} does not exist" in r.stderr
    assert "not starting" in r.stderr
    assert not (tmp_path / "run").exists()


def test_lab_file_unknown_key_is_named(tmp_path):
    lab = tmp_path / "lab.toml"
    lab.write_text(LAB.format(port=1, device="/dev/null") + "speed = 3\n")
    with pytest.raises(ValueError, match="robots\\[0\\].speed"):
        components.load_lab_file(str(lab))


def test_lab_file_duplicate_robot_ids(tmp_path):
    lab = tmp_path / "lab.toml"
    lab.write_text(LAB.format(port=1, device="/dev/null") + '\n[[robots]]\nid = 1\ndevice = "/dev/null"\n')
    with pytest.raises(ValueError, match="appears twice"):
        components.load_lab_file(str(lab))


def test_unreachable_vrpn_server_is_reported():
    assert "not reachable" in components.probe_mocap(f"vrpn://epuck1@127.0.0.1:{components.free_port()}")


@pytest.mark.parametrize("extra,msg", [
    ("robots = 3\n", "'robots' must be [[robots]] tables"),
    ('[mocap]\nsource = "vrpn://b@h"\norigin_cm = ["x", 120]\n', "mocap.origin_cm must be two numbers"),
    ('[mocap]\nsource = "vrpn://b@h"\norigin_cm = [60.0]\n', "mocap.origin_cm must be two numbers"),
    ('[mocap]\nsource = "vrpn://b@h"\npreset = "motive"\n', "mocap.preset must be one of"),
    ('[mocap]\nsource = "vrpn://b@h"\nrotation_deg = "90"\n', "mocap.rotation_deg must be a number"),
    ('[mocap]\nsource = 5\n', "mocap.source must be a URL"),
    ('mocap = 3\n', "'mocap' must be a table"),
    ('[mocap]\nsource = "vrpn://b@h"\n[zenoh]\nconfig = "no-such-zenoh.json5"\n', "zenoh.config: file not found"),
])
def test_bad_lab_values_are_clear_errors_and_nothing_starts(tmp_path, extra, msg):
    robots = '[[robots]]\nid = 1\ndevice = "/dev/null"\n'
    text = extra + ("" if extra.startswith("robots") else robots)
    if extra.startswith("robots"):
        text = extra + '[mocap]\nsource = "vrpn://b@h"\n'       # top level, before any table
    r = _run(tmp_path, text)
    assert r.returncode == 2, r.stderr
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists()            # checked before anything started


def test_invalid_zenoh_config_file_is_refused_before_start(tmp_path):
    z = tmp_path / "zenoh.json5"
    z.write_text('{ mode: "peer", listen: { endpoints: [ }')
    lab = tmp_path / "lab.toml"
    lab.write_text(f'[mocap]\nsource = "vrpn://b@h"\n[zenoh]\nconfig = "{z}"\n'
                   '[[robots]]\nid = 1\ndevice = "/dev/null"\n')
    with pytest.raises(ValueError, match="not a valid Zenoh config"):
        components.load_lab_file(str(lab))
