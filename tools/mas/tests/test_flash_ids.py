"""`epuck-mas flash` robot ids: one per device, from --robot-id or a lab file; duplicates and a
count that does not match are refused before any port is opened; one id for every device only
when asked for (--same-id)."""
import pytest

from cli_helpers import run_cli
from mas_cli.flash import assign_ids


def test_ids_follow_the_devices_in_order():
    assert assign_ids(["/dev/a", "/dev/b"], [3, 4]) == {"/dev/a": 3, "/dev/b": 4}


def test_the_same_id_for_every_device_only_when_asked():
    assert assign_ids(["/dev/a", "/dev/b"], same_id=0) == {"/dev/a": 0, "/dev/b": 0}
    with pytest.raises(ValueError, match="give each robot its id"):
        assign_ids(["/dev/a", "/dev/b"])


@pytest.mark.parametrize("devices, ids, msg", [
    (["/dev/a", "/dev/b"], [3, 3], "robot id 3 given to both /dev/a and /dev/b"),
    (["/dev/a", "/dev/b"], [3], "1 robot id for 2 devices"),
    (["/dev/a", "/dev/a"], [1, 2], "device /dev/a given twice"),
    (["/dev/a"], [70000], "out of range 0..65534"),
    ([], [1], "no device given"),
])
def test_bad_id_assignments_are_refused(devices, ids, msg):
    with pytest.raises(ValueError, match=msg):
        assign_ids(devices, ids)


def test_a_lab_file_gives_each_device_its_robots_id():
    lab = [{"id": 5, "device": "/dev/a"}, {"id": 6, "device": "/dev/b"}]
    assert assign_ids([], lab=lab) == {"/dev/a": 5, "/dev/b": 6}
    assert assign_ids(["/dev/b"], lab=lab) == {"/dev/b": 6}
    with pytest.raises(ValueError, match="/dev/c is not a device of the lab file"):
        assign_ids(["/dev/c"], lab=lab)


def test_the_command_refuses_duplicate_ids_before_reading_the_hex(tmp_path):
    r = run_cli("flash", str(tmp_path / "none.hex"), "/dev/a", "/dev/b", "--robot-id", "2,2", timeout=60)
    assert r.returncode == 2 and "robot id 2 given to both" in r.stderr, r.stderr
    r = run_cli("flash", str(tmp_path / "none.hex"), "/dev/a", "--robot-id", "x", timeout=60)
    assert r.returncode == 2 and "--robot-id: expected integers" in r.stderr, r.stderr
    r = run_cli("flash", str(tmp_path / "none.hex"), "/dev/a", "--robot-id", "1", "--same-id", "0", timeout=60)
    assert r.returncode == 2 and "not allowed with" in r.stderr, r.stderr


def test_the_command_takes_ids_and_devices_from_a_lab_file(tmp_path):
    lab = tmp_path / "lab.toml"
    lab.write_text('[mocap]\nsource = "vrpn://b@h"\n[[robots]]\nid = 4\ndevice = "/dev/a"\n'
                   '[[robots]]\nid = 4\ndevice = "/dev/b"\n')
    r = run_cli("flash", str(tmp_path / "none.hex"), "--lab", str(lab), timeout=60)
    assert r.returncode == 2 and "robot id 4 appears twice" in r.stderr, r.stderr
