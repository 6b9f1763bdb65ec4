"""`epuck-mas flash` against the HIL stub's bootloader emulation: the virtual robot stores exactly
the rows of the test HEX (reset vector redirected, entry in the slot row), and a HEX that would
overwrite the bootloader is refused before anything is sent."""
import json
import os
import subprocess
import sys
import time

import pytest

from e2e_helpers import REPO, WALL_DEADLINE, mas_command

HERE = os.path.dirname(__file__)
sys.path.insert(0, os.path.join(REPO, "tools", "mas", "tests"))
from hexgen import make_hex, program  # noqa: E402

from hil_stub.control import send_command  # noqa: E402
from mas_cli import hexfile  # noqa: E402


def _start_hil(run, robots):
    proc = subprocess.Popen([sys.executable, "-u", "-m", "hil_stub", "--robots", str(robots), "--no-vrpn",
                             "--run-dir", str(run), "--time-scale", "1"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    links = []
    said = []
    deadline = time.monotonic() + WALL_DEADLINE
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        said.append(line)
        if line.startswith("robot "):
            links.append(line.split()[4])
        if line.strip() == "hil_stub ready":
            break
    if len(links) != robots:
        proc.kill()
        pytest.fail("HIL stub did not start:\n" + "".join(said) + proc.stdout.read()[-3000:], pytrace=False)
    return proc, links


@pytest.fixture
def hil(tmp_path):
    run = tmp_path / "hil"
    proc, links = _start_hil(run, 1)
    yield links[0], run
    proc.terminate()
    proc.wait(10)


def _flash(hex_path, link, *extra):
    ids = () if "--robot-id" in extra else ("--robot-id", "1")
    links = link if isinstance(link, list) else [link]
    return subprocess.run(mas_command("flash", str(hex_path), *links, "--quiet", "--reset-wait", "15", *ids, *extra),
                          cwd=REPO, capture_output=True, text=True, timeout=300)


def test_flash_writes_exactly_the_rows_of_the_hex(tmp_path, hil):
    link, run = hil
    hex_path = tmp_path / "app.hex"
    hex_path.write_text(make_hex(program(entry_pc=0x100, code_words=70)))
    r = _flash(hex_path, link, "--robot-id", "7")
    assert r.returncode == 0, r.stdout + r.stderr
    expected = {row.pc: row.data for row in hexfile.build_rows(hexfile.parse_hex(hex_path.read_text()), robot_id=7)}
    # The robot's own flash log (control socket) completes once the end packet went through the
    # link in sim time; the dump file is written in the same sim step.
    deadline = time.monotonic() + WALL_DEADLINE
    while not (seen := send_command(run / "control.sock", "flash 1")).get("completed"):
        assert time.monotonic() < deadline, f"the HIL never saw the end packet: {seen}"
        time.sleep(0.1)
    log = json.loads((run / "robot1.flash.json").read_text())
    written = {int(a, 16): bytes.fromhex(d) for a, d in log["rows"].items()}
    assert written == expected
    assert log["completed"] == 1 and log["packets_bad"] == 0


def test_flash_refuses_hex_overlapping_bootloader(tmp_path, hil):
    link, run = hil
    blocks = program()
    blocks[hexfile.BOOTLOADER_PC * 2] = bytes(8)
    hex_path = tmp_path / "bad.hex"
    hex_path.write_text(make_hex(blocks))
    r = _flash(hex_path, link)
    assert r.returncode == 2
    assert "overlaps the bootloader" in r.stderr
    # refused before the port was opened: the robot saw no bootloader session
    assert send_command(run / "control.sock", "flash 1")["sessions"] == 0
    assert not (run / "robot1.flash.json").exists()


def _flash_async(hex_path, link, *extra):
    return subprocess.Popen(mas_command("flash", str(hex_path), link, "--quiet", "--reset-wait", "15",
                                        "--robot-id", "1", *extra),
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _wait_rows(run, n):
    deadline = time.monotonic() + WALL_DEADLINE
    while time.monotonic() < deadline:
        if send_command(run / "control.sock", "flash 1")["packets_ok"] >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f"fewer than {n} rows reached the robot")


def test_pty_hang_up_mid_upload_is_retried_and_the_upload_completes(tmp_path, hil):
    link, run = hil
    hex_path = tmp_path / "big.hex"
    hex_path.write_text(make_hex(program(entry_pc=0x100, code_words=6000)))    # ~190 rows, ~2 s
    proc = _flash_async(hex_path, link, "--attempts", "5")
    _wait_rows(run, 20)
    assert send_command(run / "control.sock", "hangup 1 1")["ok"]
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, out
    assert "serial link lost" in out and "flashed" in out
    log = send_command(run / "control.sock", "flash 1")
    assert log["sessions"] >= 2 and log["completed"] >= 1


def test_pty_hang_up_for_good_fails_after_the_attempts_with_a_clear_error(tmp_path, hil):
    link, run = hil
    hex_path = tmp_path / "big.hex"
    hex_path.write_text(make_hex(program(entry_pc=0x100, code_words=6000)))
    proc = _flash_async(hex_path, link, "--attempts", "2")
    _wait_rows(run, 20)
    assert send_command(run / "control.sock", "hangup 1 never")["ok"]
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 1, out
    assert "attempt 1/2 failed: serial link lost" in out
    assert "FAILED: failed after 2 attempts" in out and "Traceback" not in out


def _flash_log(run, rid):
    deadline = time.monotonic() + WALL_DEADLINE
    while not (seen := send_command(run / "control.sock", f"flash {rid}")).get("completed"):
        assert time.monotonic() < deadline, f"robot {rid} never saw the end packet: {seen}"
        time.sleep(0.1)
    log = json.loads((run / f"robot{rid}.flash.json").read_text())
    return {int(a, 16): bytes.fromhex(d) for a, d in log["rows"].items()}


def test_each_device_gets_its_own_robot_id_and_duplicates_are_refused(tmp_path):
    run = tmp_path / "hil"
    proc, links = _start_hil(run, 2)
    try:
        hex_path = tmp_path / "app.hex"
        hex_path.write_text(make_hex(program(entry_pc=0x100, code_words=70)))
        r = _flash(hex_path, links, "--robot-id", "3,3")
        assert r.returncode == 2 and "robot id 3 given to both" in r.stderr, r.stderr
        r = subprocess.run(mas_command("flash", str(hex_path), *links, "--quiet"), cwd=REPO,
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "give each robot its id" in r.stderr, r.stderr
        for rid in (1, 2):      # refused before any port was opened
            assert send_command(run / "control.sock", f"flash {rid}")["sessions"] == 0
        r = _flash(hex_path, links, "--robot-id", "3,4")
        assert r.returncode == 0, r.stdout + r.stderr
        assert f"{links[0]}: flashed, robot id 3" in r.stdout and f"{links[1]}: flashed, robot id 4" in r.stdout
        img = hexfile.parse_hex(hex_path.read_text())
        for rid, robot_id in ((1, 3), (2, 4)):
            assert _flash_log(run, rid) == {row.pc: row.data for row in hexfile.build_rows(img, robot_id=robot_id)}
    finally:
        proc.terminate()
        proc.wait(10)
