"""A flash session against the Tiny bootloader emulation, as epuckupload runs it. Boot times are
bracketed in sim time (hil_helpers.wait_boot), never measured on the wall clock."""
import json
import os

from hil_helpers import ask, boots, open_robot, read_banner, wait_boot
from hil_stub.robot.bootloader import row_packet


def rows():
    return {0x000000: bytes(range(96)), 0x000040: bytes((7 * i) & 0xFF for i in range(96)),
            0x017F00: bytes([0xFF] * 84 + [0x2A, 0x00, 0, 0] + [0xFF] * 8)}


def test_flash_session_writes_the_expected_rows_then_boots(make_stub):
    st = make_stub(boot_window=1.1)
    port = open_robot(st)
    assert ask(port, b"R") == [b"r\r\n"]
    port.write(b"\xC1")
    assert port.read(2) == b"qK"
    for addr, data in rows().items():
        port.write(row_packet(addr, data))
        assert port.read(1) == b"K"
    bad = bytearray(row_packet(0x000080, bytes(96)))
    bad[50] ^= 0x10
    port.write(bad)
    assert port.read(1) == b"N"
    port.write(bytes([0x05, 0x00, 0x00, 0xFF]))      # success light 5 x 13.4 ms, then boot
    read_banner(port)
    log = st.flash_log(1)
    assert log["rows"] == {f"0x{a:06X}": d.hex() for a, d in rows().items()}
    assert (log["packets_ok"], log["packets_bad"], log["completed"]) == (3, 1, 1)
    dump = json.loads((st.run_dir / "robot1.flash.json").read_text())
    assert dump["rows"] == log["rows"]
    assert ask(port, b"V", 2)[0].startswith(b"v,")
    port.close()


def test_bootloader_exits_on_a_stray_byte_or_a_timeout(make_stub):
    window = 2.0
    st = make_stub(boot_window=window)
    port = open_robot(st)
    assert ask(port, b"R") == [b"r\r\n"]
    t_stray, n = boots(st)
    port.write(b"V")                                 # not 0xC1: straight to the firmware
    _, seen = wait_boot(st, 1, n)
    read_banner(port)
    assert seen - t_stray < window - 0.1             # booted by the byte, not by the window
    t_before_reset, n = boots(st)
    assert ask(port, b"R") == [b"r\r\n"]
    t_after_reset = st.sim_time()                    # the reset lies between these two
    not_yet, seen = wait_boot(st, 1, n)
    read_banner(port)
    # ~window s listening: not booted before it ends, booted right after
    assert seen - t_before_reset >= window - 0.01 and not_yet - t_after_reset < window + 0.01
    port.write(b"\xC1")                              # too late: the firmware ignores it
    st.wait_sim(0.1)
    assert st.flash_log(1)["sessions"] == 0
    assert os.path.exists(st.robot(1).pty.link_path)
    port.close()


def test_byte_timeout_inside_a_packet_boots_the_firmware(make_stub):
    st = make_stub(time_scale=4.0, boot_window=1.1)
    port = open_robot(st)
    ask(port, b"R")
    port.write(b"\xC1")
    assert port.read(2) == b"qK"
    port.write(row_packet(0x40, bytes(96))[:50])      # half a packet, then silence
    read_banner(port)
    assert st.flash_log(1)["rows"] == {}
    port.close()
