"""`epuck-mas doctor` against the HIL: a healthy robot passes, and each check's failure mode is
seen with its fault injected (slow or lossy link, dead or turned camera, IR sensor stuck high,
a robot against a wall, mocap body gone, frozen robot, no device, state server clock ahead).
The saved link profile is loaded by the HIL and reproduces the measured link."""
import json
import time

import pytest

from cli_helpers import HilProcess, run_cli
from mas_cli import components

pytestmark = pytest.mark.slow

# Open floor (no boxes), robots 25 cm apart; robot 3's camera is mounted turned +90.
WORLD = "[arena]\nwidth = 120.0\nlength = 240.0\n" + "".join(
    f'\n[[robots]]\nid = {i}\nname = "epuck{i}"\nstart = [{15 + 25 * ((i - 1) % 5)}.0, {40 + 40 * ((i - 1) // 5)}.0, 90.0]\n'
    + ("camera_orientation = 1\n" if i == 3 else "") for i in range(1, 11))


class Hil(HilProcess):
    """Ten robots on the open floor above (robot 3's camera turned +90)."""

    def __init__(self, tmp, *extra):
        tmp.mkdir(parents=True, exist_ok=True)
        world = tmp / "world.toml"
        world.write_text(WORLD)
        super().__init__(tmp, "--world", str(world), *extra)


@pytest.fixture(scope="module")
def hil(tmp_path_factory):
    h = Hil(tmp_path_factory.mktemp("doctor"))
    yield h
    h.stop()


def doctor(hil, rid, tmp_path, *args, timeout=120):
    out = tmp_path / f"doctor{rid}.json"
    r = run_cli("doctor", "--device", hil.tty[rid], "--robot-id", str(rid), "--json", str(out), "--quiet",
                *args, timeout=timeout)
    assert "Traceback" not in r.stderr, r.stderr
    results = json.loads(out.read_text()) if out.exists() else []
    return r, {x["check"]: x for x in results}


def mocap_args(hil, rid):
    return ["--mocap", f"vrpn://epuck{rid}@{hil.vrpn}", "--preset", "sim"]


def test_healthy_robot_passes_and_its_profile_reproduces_the_link_in_the_hil(hil, tmp_path):
    prof = tmp_path / "robot1.toml"
    r, res = doctor(hil, 1, tmp_path, *mocap_args(hil, 1), "--save-profile", str(prof))
    assert r.returncode == 0, r.stdout
    for check in ("firmware", "camera", "ir open", "mocap", "profile"):
        assert res[check]["status"] == "pass", (check, r.stdout)
    assert res["round trip"]["status"] in ("pass", "warn") and res["throughput"]["status"] in ("pass", "warn")
    assert "epuck-mas sercom" in res["firmware"]["figures"] and res["camera"]["data"]["orientation"] == 0
    assert res["ir wall"]["status"] == "skip"
    m = res["mocap"]["data"]
    assert abs(m["x"] - 15) < 1 and abs(m["z"] - 40) < 1 and abs(m["heading_deg"] - 90) < 2
    assert "robot  check" in r.stdout and "1      mocap" in r.stdout      # the table a user reads

    # The default HIL link is the bluetooth profile: 15 ms per radio packet, 8000 B/s. A busy
    # machine only lengthens what the doctor measures, never shortens it.
    from hil_stub.robot.profiles import load_profile
    p = load_profile(str(prof))
    assert p.latency_ms > 10 and p.throughput < 8000 * 1.1, p

    second = Hil(tmp_path / "second", "--robots", "1", "--link-profile", str(prof))
    try:
        r2, res2 = doctor(second, 1, tmp_path, "--checks", "link")
    finally:
        second.stop()
    assert res2["round trip"]["data"]["median_ms"] >= 0.8 * 2 * p.latency_ms, (p, r2.stdout)
    assert res2["throughput"]["data"]["bytes_per_s"] <= 1.1 * p.throughput, (p, r2.stdout)


def test_narrow_link_and_slow_mocap_fail_throughput_camera_rate_and_mocap_rate(tmp_path):
    narrow = tmp_path / "narrow.toml"
    narrow.write_text("throughput = 2000.0\nlatency_ms = 15.0\n")        # a quarter of the thesis's link
    h = Hil(tmp_path / "narrow", "--robots", "1", "--link-profile", str(narrow), "--mocap-rate", "5")
    try:
        r, res = doctor(h, 1, tmp_path, "--checks", "link,camera,mocap", "--requests", "10", "--images", "2",
                        *mocap_args(h, 1))
    finally:
        h.stop()
    assert r.returncode == 1
    assert res["throughput"]["status"] == "fail" and res["throughput"]["data"]["bytes_per_s"] < 2000, r.stdout
    assert res["camera"]["status"] == "fail" and res["camera"]["data"]["fps"] < 0.5, r.stdout
    assert res["mocap"]["status"] == "fail" and res["mocap"]["data"]["rate_hz"] < 10, r.stdout


def test_slow_link_fails_the_round_trip(hil, tmp_path):
    hil.send("fault 2 latency_ms=80")           # each way, on top of the bluetooth radio
    r, res = doctor(hil, 2, tmp_path, "--checks", "link", "--requests", "20")
    assert r.returncode == 1
    rt = res["round trip"]
    assert rt["status"] == "fail" and rt["data"]["median_ms"] >= 160, r.stdout
    assert "FAIL" in r.stdout and "round trip" in r.stdout


def test_lossy_link_fails_the_round_trip_without_waiting_out_every_timeout(hil, tmp_path):
    hil.send("fault 4 drop_rate=0.05")          # a 16-byte reply is lost more often than not
    t0 = time.monotonic()
    r, res = doctor(hil, 4, tmp_path, "--checks", "link", "--images", "1")
    assert r.returncode == 1
    assert res["round trip"]["status"] == "fail" and "lost" in res["round trip"]["note"], r.stdout
    assert res["throughput"]["status"] == "fail"   # a 3203-byte image never arrives whole
    assert time.monotonic() - t0 < 60


def test_dead_camera_fails_the_camera_check(hil, tmp_path):
    hil.send("camera 5 dead")
    r, res = doctor(hil, 5, tmp_path, "--checks", "firmware,camera")
    assert r.returncode == 1
    assert res["camera"]["status"] == "fail" and "flat colour" in res["camera"]["note"], r.stdout
    assert res["firmware"]["status"] == "pass"


def test_turned_camera_is_reported_and_fails_against_the_expected_mounting(hil, tmp_path):
    r, res = doctor(hil, 3, tmp_path, "--checks", "firmware,camera")
    assert res["camera"]["status"] == "warn" and "turned +90" in res["camera"]["figures"], r.stdout
    assert r.returncode == 0
    r, res = doctor(hil, 3, tmp_path, "--checks", "firmware,camera", "--camera-orientation", "0")
    assert r.returncode == 1 and res["camera"]["status"] == "fail"
    assert "expected upright" in res["camera"]["note"]


def test_ir_sensor_stuck_high_fails_the_open_space_check(hil, tmp_path):
    hil.send("ir_stuck 6 3 3000")
    r, res = doctor(hil, 6, tmp_path, "--checks", "firmware,ir")
    assert r.returncode == 1
    ir = res["ir open"]
    assert ir["status"] == "fail" and ir["data"]["values"][3] >= 3000 and "sensor 3 " in ir["note"], r.stdout
    assert all(v < 235 for s, v in enumerate(ir["data"]["values"]) if s != 3)


def test_wall_check_follows_the_robots_pose(hil, tmp_path):
    hil.send("teleport 7 60 5 -90")             # front 1.5 cm from the near wall, back to the arena
    time.sleep(0.3)
    r, res = doctor(hil, 7, tmp_path, "--checks", "firmware,ir", "--wall", "front")
    assert res["ir wall"]["status"] == "pass", r.stdout
    assert res["ir open"]["status"] == "fail"   # not in open space: the front sensors see the wall
    r, res = doctor(hil, 7, tmp_path, "--checks", "firmware,ir", "--wall", "back")
    assert res["ir wall"]["status"] == "fail" and "sensors 3, 4 facing the wall" in res["ir wall"]["note"]


def test_mocap_body_gone_fails_the_mocap_check(hil, tmp_path):
    hil.send("dropout 8 120")
    r, res = doctor(hil, 8, tmp_path, "--checks", "mocap", *mocap_args(hil, 8))
    assert r.returncode == 1
    assert res["mocap"]["status"] == "fail" and "0 poses" in res["mocap"]["figures"], r.stdout


def test_frozen_robot_fails_firmware_identity_quickly(hil, tmp_path):
    hil.send("freeze 9")
    t0 = time.monotonic()
    r, res = doctor(hil, 9, tmp_path, "--checks", "firmware,link,camera,ir")
    assert r.returncode == 1 and time.monotonic() - t0 < 30
    assert res["firmware"]["status"] == "fail" and "no answer to V" in res["firmware"]["figures"]
    assert "sercom" in res["firmware"]["note"]
    assert {res[c]["status"] for c in ("link", "camera", "ir")} == {"skip"}


def test_missing_device_is_a_clear_failure(tmp_path):
    out = tmp_path / "r.json"
    r = run_cli("doctor", "--device", str(tmp_path / "rfcomm9"), "--checks", "firmware,link", "--json", str(out),
                timeout=60)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    res = {x["check"]: x for x in json.loads(out.read_text())}
    assert res["firmware"]["status"] == "fail" and "cannot open" in res["firmware"]["figures"]


def test_clock_offset_to_the_state_servers_machine(tmp_path):
    from mas_protocol import zsession
    from mas_protocol.clock_offset import ClockResponder
    endpoint = f"tcp/127.0.0.1:{components.free_port()}"
    session = zsession.open_rendezvous(endpoint)
    try:
        out = tmp_path / "r.json"
        args = ("doctor", "--device", "/dev/null", "--checks", "clock", "--connect", endpoint, "--json", str(out))
        r = run_cli(*args, timeout=60)
        res = {x["check"]: x for x in json.loads(out.read_text())}
        assert r.returncode == 1 and res["clock"]["status"] == "fail", r.stdout   # nobody answers
        ahead = ClockResponder(session, "mas", lambda: time.time() + 0.25)        # a machine 250 ms ahead
        try:
            r = run_cli(*args, timeout=60)
        finally:
            ahead.undeclare()
        res = {x["check"]: x for x in json.loads(out.read_text())}
        c = res["clock"]
        assert c["status"] == "warn" and abs(c["data"]["offset_ms"] - 250) <= c["data"]["uncertainty_ms"] + 5, r.stdout
        assert "chrony" in c["note"] and r.returncode == 0
    finally:
        session.close()


def test_lab_file_checks_every_robot(hil, tmp_path):
    lab = tmp_path / "lab.toml"
    lab.write_text(f'[mocap]\nsource = "vrpn://epuck1,epuck10@{hil.vrpn}"\npreset = "sim"\n'
                   f'[[robots]]\nid = 1\ndevice = "{hil.tty[1]}"\n[[robots]]\nid = 10\ndevice = "{hil.tty[10]}"\n')
    hil.send("freeze 10")
    out = tmp_path / "lab.json"
    r = run_cli("doctor", "--lab", str(lab), "--checks", "firmware,mocap", "--json", str(out), "--quiet",
                "--save-profile", str(tmp_path / "robot{id}.toml"), timeout=120)
    assert r.returncode == 1, r.stdout
    res = {(x["robot"], x["check"]): x["status"] for x in json.loads(out.read_text())}
    assert res[("1", "firmware")] == "pass" and res[("1", "mocap")] == "pass"
    assert res[("10", "firmware")] == "fail" and res[("10", "mocap")] == "pass"
    assert res[("1", "profile")] == "pass" and (tmp_path / "robot1.toml").is_file()
    assert res[("10", "profile")] == "fail" and not (tmp_path / "robot10.toml").exists()
    r = run_cli("doctor", "--lab", str(lab), "--save-profile", str(tmp_path / "one.toml"), timeout=60)
    assert r.returncode == 2 and "{id}" in r.stderr


def test_bad_arguments_are_refused(tmp_path):
    r = run_cli("doctor", "--device", "/dev/null", "--checks", "firmware,speed", timeout=60)
    assert r.returncode == 2 and "unknown check 'speed'" in r.stderr
    lab = tmp_path / "lab.toml"
    lab.write_text('[mocap]\nsource = "vrpn://a@h"\n[[robots]]\nid = 1\ndevice = "/dev/null"\nspeed = 3\n')
    r = run_cli("doctor", "--lab", str(lab), timeout=60)
    assert r.returncode == 2 and "robots[0].speed" in r.stderr and "Traceback" not in r.stderr


class StockRobot:
    """A pty answering as stock GCtronic sercom does (V, I, binary -'N' and -'I'; no #
    extensions, no streaming): enough for the doctor's stock-firmware path."""
    V = b"v,Version 1.2.2 August 2008 GCtronic\r\nHW version: 0\r\n"

    def __init__(self):
        import os
        import threading
        import tty
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.device = os.ttyname(slave)
        self._slave = slave
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _answer(self, line: bytes) -> bytes:
        cmd = line.strip(b"\x00").upper()[:1]
        return {b"V": self.V, b"I": b"i,1,40,40,8,3200\r\n"}.get(cmd, b"z,Command not found\r\n" if cmd else b"")

    def _serve(self):
        import os
        import select
        line = b""
        while not self._stop.is_set():
            if not select.select([self.master], [], [], 0.05)[0]:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            out = b""
            for b in data:
                if b >= 0x80:
                    out += {0xB2: bytes(range(16)), 0xB7: b"\x01\x28\x28" + bytes(i % 251 for i in range(3200))}.get(b, b"")
                elif b in (0x0D, 0x0A):
                    out += self._answer(line)
                    line = b""
                elif b:
                    line += bytes([b])
            if out:
                os.write(self.master, out)

    def close(self):
        import os
        self._stop.set()
        self.thread.join(2)
        os.close(self.master)
        os.close(self._slave)


def test_stock_firmware_warns_and_its_camera_is_polled(tmp_path):
    robot = StockRobot()
    try:
        out = tmp_path / "r.json"
        r = run_cli("doctor", "--device", robot.device, "--checks", "firmware,link,camera", "--json", str(out),
                    "--quiet", timeout=60)
    finally:
        robot.close()
    res = {x["check"]: x for x in json.loads(out.read_text())}
    assert r.returncode == 0, r.stdout
    assert res["firmware"]["status"] == "warn" and "GCtronic" in res["firmware"]["figures"]
    assert "no command watchdog" in res["firmware"]["note"]
    assert res["round trip"]["status"] == "pass" and res["round trip"]["data"]["answered"] == 50
    cam = res["camera"]
    assert "polled" in cam["figures"] and "mounting not reported" in cam["figures"] and cam["data"]["orientation"] is None


def _publish_poses(endpoint, age_s, stop, skew_s=0.0):
    """Poses of robot 1 on the bus at 50 Hz, stamped age_s in the past (a late bridge) on a clock
    skew_s ahead of this machine's (a bridge on another machine)."""
    from mas_protocol import bus, zsession
    from mas_protocol.clock import MissionClock
    clock, seq = MissionClock(), 0
    s = zsession.open_client(endpoint)
    try:
        while not stop.is_set():
            now = clock.now() + skew_s
            s.put(bus.key_pose("mas", 1), bus.encode_pose(1, seq, now - age_s, now - age_s, 30.0, 50.0, 0.0, True))
            seq += 1
            time.sleep(0.02)
    finally:
        s.close()


@pytest.mark.parametrize("age_s,fails", [(0.0, False), (0.5, True)])
def test_mocap_from_the_bus_checks_the_age_of_the_poses(tmp_path, age_s, fails):
    import threading
    from mas_protocol import zsession
    endpoint = f"tcp/127.0.0.1:{components.free_port()}"
    session = zsession.open_rendezvous(endpoint)
    stop = threading.Event()
    pub = threading.Thread(target=_publish_poses, args=(endpoint, age_s, stop), daemon=True)
    pub.start()
    try:
        out = tmp_path / "r.json"
        r = run_cli("doctor", "--device", "/dev/null", "--checks", "mocap", "--connect", endpoint, "--json", str(out),
                    timeout=60)
    finally:
        stop.set()
        pub.join(5)
        session.close()
    m = {x["check"]: x for x in json.loads(out.read_text())}["mocap"]
    assert (m["status"] == "fail") == fails, r.stdout
    assert m["data"]["age_ms"] >= age_s * 1e3 and abs(m["data"]["x"] - 30) < 1e-3
    if fails:
        assert "ms old when they arrive" in m["note"] and r.returncode == 1


def test_bus_pose_ages_are_taken_on_the_state_servers_clock(tmp_path):
    """The bridge and state server on a machine 0.5 s ahead: uncorrected, its poses would look
    0.5 s in the future; the doctor ages them with the measured clock offset."""
    import threading
    from mas_protocol import zsession
    from mas_protocol.clock_offset import ClockResponder
    endpoint = f"tcp/127.0.0.1:{components.free_port()}"
    session = zsession.open_rendezvous(endpoint)
    ahead = ClockResponder(session, "mas", lambda: time.time() + 0.5)
    stop = threading.Event()
    pub = threading.Thread(target=_publish_poses, args=(endpoint, 0.0, stop, 0.5), daemon=True)
    pub.start()
    try:
        out = tmp_path / "r.json"
        r = run_cli("doctor", "--device", "/dev/null", "--checks", "mocap,clock", "--connect", endpoint,
                    "--json", str(out), timeout=60)
    finally:
        stop.set()
        pub.join(5)
        ahead.undeclare()
        session.close()
    res = {x["check"]: x for x in json.loads(out.read_text())}
    assert res["clock"]["status"] == "warn" and abs(res["clock"]["data"]["offset_ms"] - 500) < 50, r.stdout
    m = res["mocap"]
    assert abs(m["data"]["age_ms"]) < 100 and "clock offset corrected" in m["figures"], r.stdout
    assert m["status"] != "fail"
