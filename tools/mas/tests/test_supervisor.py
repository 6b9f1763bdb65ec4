"""Process supervision: a component that exits at once is reported with its own error at once;
the log copy survives a full disk (the component never blocks on its pipe); a tool killed with
SIGKILL takes its components with it; a lost serial link is noticed from telemetry; a dead
state server is restarted in place, a bounded number of times, and each restart is recorded."""
import os
import subprocess
import sys
import textwrap
import time
from types import SimpleNamespace

import pytest

from mas_cli.supervisor import Component, ComponentError, LinkWatch, Restarter, Supervisor
from procs import wait_none_with

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "host", "state_server", "tests"))
from smalldisk import fill, small_disk  # noqa: E402


def _py(code: str) -> list[str]:
    return [sys.executable, "-u", "-c", textwrap.dedent(code)]


def test_component_that_exits_at_once_is_reported_with_its_error_not_a_timeout(tmp_path):
    sup = Supervisor()
    comp = Component("broken", _py("import sys; print('error: no such world file w.toml'); sys.exit(2)"),
                     str(tmp_path / "logs" / "broken.log"), ready=r"broken ready")
    t0 = time.monotonic()
    with pytest.raises(ComponentError) as e:
        sup.start(comp, ready_timeout=60)
    assert time.monotonic() - t0 < 30               # not the 60 s ready timeout
    assert "exited with status 2 before it was ready" in str(e.value)
    assert "no such world file w.toml" in str(e.value)


def test_component_exit_is_seen_even_when_a_child_holds_its_output_open(tmp_path):
    # The component leaves a child with its stdout: no EOF, but the exit is still reported.
    code = """
        import subprocess, sys
        subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
        print("error: bad preset 'motive'")
        sys.exit(2)
    """
    sup = Supervisor()
    comp = Component("bridge", _py(code), str(tmp_path / "bridge.log"), ready=r"bridge ready")
    t0 = time.monotonic()
    with pytest.raises(ComponentError, match="status 2 before it was ready"):
        sup.start(comp, ready_timeout=60)
    assert time.monotonic() - t0 < 30
    sup.stop_all()                                   # the child goes with the group
    assert wait_none_with("time.sleep(30)") == []


def test_log_copy_survives_a_full_disk_and_the_component_never_blocks(tmp_path):
    code = """
        import sys, time
        for k in range(40000):
            print(f"line {k} " + "x" * 100)
        print("done writing", flush=True)
        time.sleep(60)
    """
    with small_disk(tmp_path / "disk", "1m") as disk:
        fill(disk)
        (disk / "filler").unlink()
        with open(disk / "filler2", "wb") as f:       # leave ~200 KB: the 4 MB log cannot fit
            f.write(b"\0" * (800 * 1024))
        comp = Component("chatty", _py(code), str(disk / "logs" / "chatty.log"), ready=r"done writing")
        sup = Supervisor()
        try:
            sup.start(comp, ready_timeout=120)      # it got through all its output
            assert comp.alive() and comp.log_error == "No space left on device"
            assert comp.lines[-1] == "done writing"
        finally:
            sup.stop_all()
        assert not comp.alive()


def test_tool_killed_with_sigkill_takes_its_components_along(tmp_path):
    marker = f"marker-{os.getpid()}-{time.monotonic_ns()}"
    tool = _py(f"""
        import sys, time
        sys.path.insert(0, {os.path.dirname(os.path.dirname(__file__))!r})
        from mas_cli.supervisor import Component, Supervisor
        sup = Supervisor()
        for k in range(3):
            sup.start(Component(f"c{{k}}", [sys.executable, "-u", "-c",
                                            "import time; print('up', flush=True); time.sleep(120) # {marker}"],
                                {str(tmp_path)!r} + f"/c{{k}}.log", ready="up"))
        print("all up", flush=True)
        time.sleep(120)
    """)
    p = subprocess.Popen(tool, stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "all up"
        assert len([pid for pid, _ in wait_none_with(marker, timeout=0) if pid != p.pid]) == 3
        p.kill()
        p.wait(10)
        assert wait_none_with(marker, timeout=20) == []
    finally:
        if p.poll() is None:
            p.kill()


def _tel(link):
    return SimpleNamespace(link=link)


def test_link_watch_reports_a_robot_whose_link_stays_down():
    w = LinkWatch([1, 2], now=0.0, lost_after_s=15.0)
    up, down = 1, 2
    t = {1: _tel(up), 2: _tel(up)}
    assert w.update(t, 1.0) == ({}, [])
    for s in range(2, 40):                          # robot 1 reconnecting for good
        t = {1: _tel(down), 2: _tel(up)}
        lost, back = w.update(t, float(s))
        if lost:
            break
    assert s == 16 and list(lost) == [1] and "serial link down" in lost[1]
    lost, back = w.update({1: _tel(up), 2: _tel(up)}, 50.0)
    assert back == [1] and 1 not in w.lost


def test_link_watch_reports_a_robot_without_telemetry():
    w = LinkWatch([3], now=0.0, lost_after_s=15.0)
    same = _tel(1)
    w.update({3: same}, 1.0)
    lost, _ = w.update({3: same}, 20.0)              # the same (old) message: nothing new
    assert "no telemetry" in lost[3]


# A component that keeps a count of its starts in a file (as the state server resumes from its
# journal) and says which start it is in its ready line.
_COUNTING = """
    import os, sys, time
    path = sys.argv[1]
    n = int(open(path).read()) + 1 if os.path.exists(path) else 1
    open(path, "w").write(str(n))
    print(f"server ready start {n}", flush=True)
    time.sleep(120)
"""


def _counting(tmp_path, name="state_server"):
    return Component(name, _py(_COUNTING) + [str(tmp_path / "starts")], str(tmp_path / f"{name}.log"),
                     ready=r"server ready start (\d+)")


def test_dead_state_server_is_restarted_in_place_and_the_restart_recorded(tmp_path):
    sup = Supervisor()
    comp = _counting(tmp_path)
    sup.start(comp, ready_timeout=60)
    r = Restarter(sup, log=lambda *a, **k: None)
    try:
        comp.proc.kill()
        comp.proc.wait(10)
        assert sup.dead() == [comp] and r.can_restart(comp)
        new = r.restart(comp, mission_s=12.5)
        assert new is not None and new.alive() and new is not comp
        assert sup.components == [new]                     # in its place: stop_all stops it
        assert new._match.group(1) == "2"                  # its second start, same command
        [rec] = r.records()
        assert rec["component"] == "state_server" and rec["exit_status"] == -9
        assert rec["died_at_mission_s"] == 12.5 and 0 <= rec["recovery_s"] < 60
        log = (tmp_path / "state_server.log").read_text()
        assert log.count(" start: ") == 2                   # one log, both runs
    finally:
        sup.stop_all()
    assert not new.alive()


def test_restarts_are_bounded_and_other_components_are_not_restarted(tmp_path):
    sup = Supervisor()
    r = Restarter(sup, max_restarts=2, log=lambda *a, **k: None)
    comp = _counting(tmp_path)
    sup.start(comp, ready_timeout=60)
    other = _counting(tmp_path, name="hil_stub")
    try:
        for k in range(2):
            comp.proc.kill()
            comp.proc.wait(10)
            comp = r.restart(comp, mission_s=float(k))
            assert comp is not None
        comp.proc.kill()
        comp.proc.wait(10)
        assert not r.can_restart(comp)                    # a component that keeps dying is reported
        assert not r.can_restart(other)                   # only those that resume from a journal
        assert r.count("state_server") == 2
    finally:
        sup.stop_all()


def test_a_restart_that_does_not_come_up_is_recorded_with_its_error(tmp_path):
    sup = Supervisor()
    flag = tmp_path / "broken"
    code = f"""
        import os, sys, time
        if os.path.exists({str(flag)!r}):
            print("error: journal unreadable"); sys.exit(3)
        print("server ready start 1", flush=True); time.sleep(120)
    """
    comp = Component("state_server", _py(code), str(tmp_path / "s.log"), ready=r"server ready")
    sup.start(comp, ready_timeout=60)
    r = Restarter(sup, log=lambda *a, **k: None)
    try:
        flag.write_text("x")
        comp.proc.kill()
        comp.proc.wait(10)
        assert r.restart(comp, mission_s=3.0) is None
        [rec] = r.records()
        assert rec["recovery_s"] is None and "exited with status 3 before it was ready" in rec["error"]
    finally:
        sup.stop_all()


def test_an_agent_host_restarted_without_its_device_is_up_and_waiting(tmp_path):
    """The soak's agent host restarted while its pty was hung up exited at once, three times: it
    now waits for the device; the tool takes it as up (no 60 s ready wait), says so, records it."""
    from mas_cli.components import AGENT_READY
    flag = tmp_path / "hung_up"
    code = f"""
        import os, time
        if os.path.exists({str(flag)!r}):
            print("warning: agent_host 1 waiting for its device /tmp/robot1.tty: it does not exist", flush=True)
        else:
            print("agent_host 1 ready: device /tmp/robot1.tty", flush=True)
        time.sleep(120)
    """
    sup = Supervisor()
    comp = Component("agent_host_1", _py(code), str(tmp_path / "a.log"), ready=AGENT_READY)
    sup.start(comp, ready_timeout=60)
    said = []
    r = Restarter(sup, names=("agent_host_1",), log=lambda *a, **k: said.append(" ".join(map(str, a))))
    try:
        flag.write_text("x")
        comp.proc.kill()
        comp.proc.wait(10)
        new = r.restart(comp, mission_s=40.0)
        assert new is not None and new.alive()
        [rec] = r.records()
        assert rec["waiting"] == "its device" and rec["recovery_s"] < 60
        assert any("up again" in s and "waiting for its device" in s for s in said), said
    finally:
        sup.stop_all()
