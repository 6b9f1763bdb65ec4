"""`epuck-mas lab`: the lab file is validated and nothing starts when a robot's device is missing."""
import pytest

from cli_helpers import HilProcess, run_cli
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


# --- A camera mission without its camera (against the HIL) --------------------------------------
# Polling over the bluetooth profile cannot fit image strips between proximity polls, so the
# agent host switches its camera off and says why (log line, bus event 6): a real cause, forced
# with link.stream_rate_hz = 0 even though the HIL's firmware can stream.

POLL = "[link]\nstream_rate_hz = 0\n"


class _Hil(HilProcess):
    """One HIL robot at x1 over the bluetooth link profile, with its VRPN server."""

    def __init__(self, tmp):
        super().__init__(tmp, "--robots", "1", "--link-profile", "bluetooth")
        self.tty = self.tty[1]

    def lab_file(self, tmp_path):
        lab = tmp_path / "lab.toml"
        lab.write_text(f'[mocap]\nsource = "vrpn://epuck1@{self.vrpn}"\npreset = "sim"\n\n'
                       f'[[robots]]\nid = 1\ndevice = "{self.tty}"\n')
        return lab


@pytest.fixture(scope="module")
def hil(tmp_path_factory):
    h = _Hil(tmp_path_factory.mktemp("lab_hil"))
    yield h
    h.stop()


def _lab(hil, tmp_path, *extra, time_limit=30):
    import json
    poll = tmp_path / "poll.toml"
    poll.write_text(POLL)
    run = tmp_path / "run"
    r = run_cli("lab", str(hil.lab_file(tmp_path)), "--run-dir", str(run), "--agent-config", str(poll),
                "--time-limit", str(time_limit), "--quiet", *extra, timeout=150)
    summary = run / "summary.json"
    result = json.loads(summary.read_text())["result"] if summary.exists() else None
    return r, result


@pytest.mark.slow
def test_lab_stops_a_camera_mission_whose_camera_is_off(hil, tmp_path):
    r, result = _lab(hil, tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "robot 1: camera off: image strips cannot fit" in r.stderr, r.stderr
    assert "--allow-no-camera" in r.stderr and "Traceback" not in r.stderr
    # stopped for that reason, not at the time limit; the final lines name the robot
    assert result is not None and result.startswith("aborted: robot 1 camera off") \
        or "failed start" in (r.stderr + r.stdout), (result, r.stdout, r.stderr)
    if result is not None:
        assert "robot 1: CAMERA OFF: image strips cannot fit" in r.stdout, r.stdout


@pytest.mark.slow
def test_lab_runs_on_without_the_camera_when_allowed(hil, tmp_path):
    r, result = _lab(hil, tmp_path, "--allow-no-camera", time_limit=8)
    assert result and result.startswith("aborted: time limit"), (result, r.stdout, r.stderr)
    assert "running on without it (--allow-no-camera)" in r.stdout, r.stdout
    assert "robot 1: CAMERA OFF: image strips cannot fit" in r.stdout, r.stdout
    assert "stopping the camera mission" not in r.stderr


@pytest.mark.slow
def test_lab_without_cameras_has_nothing_to_refuse(hil, tmp_path):
    r, result = _lab(hil, tmp_path, "--no-camera", time_limit=8)
    assert result and result.startswith("aborted: time limit"), (result, r.stdout, r.stderr)
    assert "CAMERA OFF" not in r.stdout and "camera off" not in r.stderr, r.stdout + r.stderr


@pytest.mark.slow
def test_sim_runs_on_without_the_camera_and_says_so_last(tmp_path):
    poll = tmp_path / "poll.toml"
    poll.write_text(POLL)
    r = run_cli("sim", "--robots", "1", "--time-scale", "1", "--link-profile", "bluetooth", "--agent-config",
                str(poll), "--time-limit", "8", "--run-dir", str(tmp_path / "run"), "--quiet", timeout=150)
    assert "mission aborted: time limit" in r.stdout, r.stdout + r.stderr
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("  robot 1: CAMERA OFF: image strips cannot fit"), r.stdout


# --- per-robot settings (lab file [[robots]] keys, world robots[].agent) ---------------------

@pytest.mark.parametrize("extra, msg", [
    ("ir_offset = [0, 0, 0, 0, 0, 0, 0, 0]\n", "unknown key 'robots[0].ir_offset'"),
    ("ir_offsets = [0, 0, 0]\n", "robots[0].ir_offsets must be 8 integers 0..4095"),
    ("ir_offsets = [0, 0, 0, 0, 0, 0, 0, 5000]\n", "robots[0].ir_offsets must be 8 integers"),
    ("ir_threshold = -1\n", "robots[0].ir_threshold must be an integer 0..4096 or 8"),
    ("ir_threshold = [300, 300]\n", "robots[0].ir_threshold must be an integer 0..4096 or 8"),
    ('calibrate_ir = "no"\n', "robots[0].calibrate_ir must be true or false"),
    ("wheel_factor = 1.02\n", "robots[0].wheel_factor must be [left, right]"),
    ("wheel_factor = [1.0, 3.0]\n", "robots[0].wheel_factor must be [left, right], each 0.5..2"),
    ("camera_orientation = 4\n", "robots[0].camera_orientation must be 0 upright"),
    ('link_profile = "no-such-profile.toml"\n', "robots[0].link_profile: link profile"),
    ("agent = 3\n", "robots[0].agent must be a table of [section] tables"),
    ("[robots.agent]\nmu1 = 0.5\n", "robots[0].agent must be a table of [section] tables"),
    ("ir_threshold = 300\n[robots.agent.avoidance]\nthresholds = [1, 1, 1, 1, 1, 1, 1, 1]\n",
     "ir_threshold and agent.avoidance.thresholds set the same thing"),
])
def test_bad_per_robot_keys_are_named(tmp_path, extra, msg):
    lab = tmp_path / "lab.toml"
    lab.write_text(LAB.format(port=1, device="/dev/null") + extra)
    with pytest.raises(ValueError) as e:
        components.load_lab_file(str(lab))
    assert msg in str(e.value)


def test_per_robot_keys_become_that_robots_agent_settings(tmp_path):
    from mas_cli import robot_settings
    lab = tmp_path / "lab.toml"
    lab.write_text(LAB.format(port=1, device="/dev/null")
                   + "ir_threshold = 310\ncalibrate_ir = false\nir_offsets = [5, 0, 0, 0, 0, 0, 0, 9]\n"
                     "wheel_factor = [1.0, 1.04]\ncamera_orientation = 2\nlink_profile = \"ideal\"\n"
                     "[robots.agent.planner]\nmu1 = 0.5\n"
                     '[[robots]]\nid = 2\ndevice = "/dev/null"\n')
    first, second = components.load_lab_file(str(lab))["robots"]
    assert robot_settings.overrides(first) == {
        "planner": {"mu1": 0.5}, "avoidance": {"thresholds": [310] * 8},
        "ir": {"calibrate": False, "offsets": [5, 0, 0, 0, 0, 0, 0, 9]},
        "wheel": {"factors": [1.0, 1.04]}, "camera": {"orientation": 2}}
    assert robot_settings.overrides(second) == {}


def test_unknown_agent_key_of_a_robot_stops_the_lab_before_anything_starts(tmp_path):
    r = _run(tmp_path, LAB.format(port=components.free_port(), device="/dev/null")
             + "[robots.agent.planner]\nmu9 = 0.5\n")
    assert r.returncode != 0
    assert "robots[0]: unknown key 'planner.mu9'" in r.stderr, r.stderr
    assert "not starting" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists()


def test_unknown_agent_key_of_a_world_robot_stops_the_sim_before_anything_starts(tmp_path):
    world = tmp_path / "w.toml"
    world.write_text('[[robots]]\nid = 1\nname = "epuck1"\nstart = [30.0, 30.0, 90.0]\n'
                     "[robots.agent.avoidance]\nthreshold = 300\n")
    r = run_cli("sim", "--robots", "1", "--world", str(world), "--time-scale", "1",
                "--run-dir", str(tmp_path / "run"), timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "world robot 1 agent: unknown key 'avoidance.threshold'" in r.stderr, r.stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_lab_robot_settings_reach_its_agent_host_and_the_calibration_is_recorded(hil, tmp_path):
    import json
    poll = tmp_path / "poll.toml"
    poll.write_text(POLL)
    lab = hil.lab_file(tmp_path)
    lab.write_text(lab.read_text() + "ir_threshold = 310\ncamera_orientation = 1\n"
                   "[robots.agent.planner]\nmu1 = 0.5\n")
    run = tmp_path / "run"
    r = run_cli("lab", str(lab), "--run-dir", str(run), "--agent-config", str(poll), "--no-camera",
                "--time-limit", "3", "--quiet", timeout=150)
    assert "mission aborted: time limit" in r.stdout, r.stdout + r.stderr
    log = (run / "logs" / "agent_host_1.log").read_text()
    said = next(line for line in log.splitlines() if "settings other than the defaults" in line)
    for want in ("link.stream_rate_hz = 0", "camera.orientation = 1", "planner.mu1 = 0.5",
                 "avoidance.thresholds = [310, 310, 310, 310, 310, 310, 310, 310]"):
        assert want in said, said          # --agent-config and the robot's own keys over it
    cal = json.loads((run / "agent-1-calibration.json").read_text())
    assert cal["calibrated"] and cal["error"] == "" and cal["thresholds"] == [310] * 8, cal
    assert len(cal["before_k"]) == 8 and len(cal["after_k"]) == 8
    assert "IR calibration: K done in open space" in log


SETTINGS_WORLD = """
[arena]
width = 60.0
length = 90.0

[[robots]]
id = 1
name = "epuck1"
start = [15.0, 30.0, 90.0]
ir_offsets = [40, 0, 0, 0, 0, 0, 0, 90]

[[robots]]
id = 2
name = "epuck2"
start = [45.0, 30.0, 90.0]
[robots.agent.planner]
mu1 = 0.5
[robots.agent.ir]
calibrate = false
offsets = [1, 2, 3, 4, 5, 6, 7, 8]
"""


@pytest.mark.slow
def test_sim_world_robot_settings_reach_that_robots_agent_host_only(tmp_path):
    import json
    world = tmp_path / "w.toml"
    world.write_text(SETTINGS_WORLD)
    run = tmp_path / "run"
    r = run_cli("sim", "--robots", "2", "--world", str(world), "--time-scale", "1", "--time-limit", "3",
                "--run-dir", str(run), "--quiet", "--no-camera", timeout=150)
    assert "mission aborted: time limit" in r.stdout, r.stdout + r.stderr

    def said(rid):
        log = (run / "logs" / f"agent_host_{rid}.log").read_text()
        return next(line for line in log.splitlines() if "settings other than the defaults" in line)
    assert "planner.mu1 = 0.5" in said(2) and "ir.calibrate = false" in said(2)
    assert "planner.mu1" not in said(1) and "ir.calibrate" not in said(1)
    first = json.loads((run / "agent-1-calibration.json").read_text())
    second = json.loads((run / "agent-2-calibration.json").read_text())
    # Robot 1 calibrated in open space: its own sensor bias read before K, gone after it.
    assert first["calibrated"], first
    assert first["before_k"][0] == pytest.approx(40, abs=3) and first["before_k"][7] == pytest.approx(90, abs=3)
    assert max(first["after_k"]) < 3, first
    # Robot 2 was told not to: its configured offsets are what its host subtracts.
    assert not second["calibrated"] and second["offsets"] == [1, 2, 3, 4, 5, 6, 7, 8], second


def test_lab_refuses_to_start_when_an_agent_host_said_camera_off(tmp_path, capsys):
    # the start-up path: the agent host logged the reason before it was ready
    import threading
    from mas_cli.mission import CameraGuard, CameraOff
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "agent_host_2.log").write_text(
        "12:00:00.000Z warning: camera off: the firmware streams no camera frames\n")
    g = CameraGuard.__new__(CameraGuard)          # no bus: only the log is read here
    g.lock, g.off, g.allow = threading.Lock(), {}, False
    with pytest.raises(CameraOff, match="robot 2: camera off: the firmware streams no camera frames. A camera "
                                        "mission does not start without its cameras: pass --allow-no-camera"):
        g.check_started(str(tmp_path), 2)
    g.check_started(str(tmp_path), 1)              # robot 1 said nothing
    g.allow = True
    g.check_started(str(tmp_path), 2)
    assert "running on without it (--allow-no-camera)" in capsys.readouterr().out


def test_a_robots_link_profile_file_is_found_beside_the_lab_file(tmp_path):
    (tmp_path / "epuck1-link.toml").write_text("latency_ms = 40.0\n")
    lab = tmp_path / "lab.toml"
    lab.write_text(LAB.format(port=1, device="/dev/null") + 'link_profile = "epuck1-link.toml"\n')
    assert components.load_lab_file(str(lab))["robots"][0]["link_profile"] == "epuck1-link.toml"
    (tmp_path / "epuck1-link.toml").write_text("latency = 40.0\n")
    with pytest.raises(ValueError, match="robots\\[0\\].link_profile: .*unknown key 'latency'"):
        components.load_lab_file(str(lab))
