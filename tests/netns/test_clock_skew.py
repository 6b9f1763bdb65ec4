"""Hosts whose clocks disagree (docs/multi-machine.md): the agent host of robot 1 runs 2.5 s
ahead of the state server's machine (MAS_CLOCK_SKEW_S, the test hook of its mission clock; a
time namespace cannot move the wall clock). It measures the offset over the bus and corrects
its pose ages by it: its robot drives like the other one, with no false staleness."""
import re
import statistics

import pytest

from netns_mission import moved, stopped

SKEW_S = 2.5
MAX_POSE_AGE_S = 0.3       # safety.max_pose_age_s, the agent host's default
_OFFSET = r"clock offset to the state server: ([-+][0-9.]+) s \(round trip ([0-9.]+) ms\)"
_AGE = re.compile(r"status t=\S+ mode (\S+) .* pose age ([0-9.]+)s .* clock offset ([-+][0-9.]+)s"
                  r".*?(?: stop_reason (\d+))?$")


@pytest.mark.slow
def test_a_host_with_a_skewed_clock_drives_with_correct_pose_ages(spread):
    m = spread(skew={1: SKEW_S})
    got = m.wait_log(1, _OFFSET, sim_s=30)
    offset, rtt_ms = float(got.group(1)), float(got.group(2))
    # Server clock minus this host's: -2.5 s, within half the round trip (+ the scheduling of a
    # busy machine). Uncorrected, every pose would be 2.5 s old: 8 x the 0.3 s bound.
    assert abs(offset + SKEW_S) <= rtt_ms / 2000 + 0.05, got.group(0)
    assert abs(offset) > MAX_POSE_AGE_S
    st0 = m.status()
    n0 = len(m.agents[1].lines)
    st1, _ = m.wait_until(lambda st: st["sim_time"] >= st0["sim_time"] + 12, "12 s of mission", sim_s=20)
    # Both robots explore; the skewed one is not held by a stale pose.
    for rid in (1, 2):
        d = moved(m.robot(st0, rid), m.robot(st1, rid))
        assert d > 5.0, f"robot {rid} moved only {d:.1f} cm in 12 s"
    status = [_AGE.search(ln) for ln in m.agents[1].lines[n0:]]
    status = [s for s in status if s]
    assert len(status) >= 5, m.agents[1].tail()
    ages = [float(s.group(2)) for s in status]
    assert statistics.median(ages) < MAX_POSE_AGE_S / 2, ages
    assert all(abs(float(s.group(3)) + SKEW_S) < 0.05 for s in status)
    stale = [s.group(0) for s in status if s.group(1) == "stop" or int(s.group(4) or 0) & 1]
    assert len(stale) <= 1, stale          # mode stop, or stop_reason bit 1: pose stale
    assert not stopped(m.robot(st1, 1)) or not stopped(m.robot(st0, 1))
    # What it publishes is stamped on the server's clock (its own + the offset): its telemetry
    # arrives as fresh as the other robot's (a stamp is taken at the start of a 0.1 s step), not
    # 2.5 s from the future.
    late = {rid: statistics.median(m.stamp_errors(rid)[-50:] or [99.0]) for rid in (1, 2)}
    assert abs(late[2]) < 0.5 and abs(late[1] - late[2]) < 0.05, late
