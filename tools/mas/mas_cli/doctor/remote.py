"""The checks away from the robot: its mocap body (from the source or the bus) and the clock
offset to the state server's machine."""
from __future__ import annotations

import logging
import math
import statistics
import time

from mas_protocol.clock import MissionClock

from .results import Limits, Result, _grade, _worst


def check_mocap(rid: str, body: str, source: str | None, frame: dict, session, prefix: str, robot_id: int,
                seconds: float, lim: Limits, clock: MissionClock, offset_s: float | None = None) -> Result:
    """From the mocap source directly (URL, the frame as the bridge would apply it) or, with a
    bus session, the poses the tracking bridge publishes for robot_id. offset_s: the state
    server's clock minus ours, when measured: bus stamps (the bridge's clock, on the state
    server's machine) are aged on that clock, as the agents do."""
    got: list[tuple[float, float, float, float, float]] = []     # (recv mono, age s|nan, x, z, heading)
    if source is not None:
        from mas_protocol.rejects import RejectCounter
        from tracking_bridge.config import BridgeConfig
        from tracking_bridge.sources import SourceUrlError, open_sources
        try:
            tf = BridgeConfig(frame=dict(frame)).transform()
            srcs = open_sources([source], RejectCounter(logging.getLogger("doctor.mocap")))
        except (SourceUrlError, ValueError) as e:
            return Result(rid, "mocap", "fail", f"source {source}: {e}", "")

        def sink(batch):
            now_m = clock.now()
            for p in batch:
                if p.name != body or not p.valid:
                    continue
                try:
                    x, z, h = tf.apply(p.pos, p.quat)
                except ValueError:
                    continue
                age = now_m - p.source_time if abs(now_m - p.source_time) < 3600 else math.nan
                got.append((p.recv_time, age, x, z, h))
        for s in srcs:
            s.start(sink)
        time.sleep(clock.to_wall_interval(seconds))
        for s in srcs:
            s.stop()
        where = source
    else:
        from mas_protocol import bus

        def on_pose(sample):
            try:
                p = bus.decode(bytes(sample.payload.to_bytes()), expect="P")
            except Exception:
                return
            if p.tracking_valid:
                got.append((time.monotonic(), clock.now() + (offset_s or 0.0) - p.stamp, p.x, p.z, p.heading))
        sub = session.declare_subscriber(bus.key_pose(prefix, robot_id), on_pose)
        time.sleep(clock.to_wall_interval(seconds))
        sub.undeclare()
        where = f"bus {bus.key_pose(prefix, robot_id)}"
    samples = list(got)
    if len(samples) < 2:
        return Result(rid, "mocap", "fail", f"body {body}: {len(samples)} poses in {seconds:.0f} s from {where}",
                      "not tracked: markers hidden, body not defined or not streamed, or the wrong name")
    t = [s[0] for s in samples]
    span = (t[-1] - t[0]) * clock.scale
    rate = (len(samples) - 1) / span if span > 0 else 0.0
    gaps = [(b - a) * clock.scale for a, b in zip(t, t[1:])]
    head = ((t[0] - (time.monotonic() - clock.to_wall_interval(seconds))) * clock.scale)
    tail = (time.monotonic() - t[-1]) * clock.scale
    gap = max(gaps + [head, tail])
    ages = [s[1] for s in samples if not math.isnan(s[1])]
    age = statistics.median(ages) * 1e3 if ages else None
    _, _, x, z, h = samples[-1]
    status = _grade(rate, lim.mocap_rate_hz, low_is_bad=True)
    notes = []
    if gap > lim.mocap_gap_s:
        status = "fail"
        notes.append(f"the body was not seen for {gap:.2f} s (the bridge calls a pose stale after "
                     f"{lim.mocap_gap_s} s): markers hidden or out of the cameras' view")
    if age is not None and age < -lim.mocap_age_ms[0]:
        status = _worst(status, "warn")
        notes.append(f"poses stamped {-age:.0f} ms in the future: the clocks are not synchronised")
    if age is not None:
        status = _worst(status, _grade(age, lim.mocap_age_ms))
        if age > lim.mocap_age_ms[0]:
            notes.append(f"poses {age:.0f} ms old when they arrive (bounds {lim.mocap_age_ms[0]:.0f}/"
                         f"{lim.mocap_age_ms[1]:.0f} ms): latency, or clocks not synchronised")
    if rate < lim.mocap_rate_hz[0]:
        notes.append(f"bounds {lim.mocap_rate_hz[0]:.0f}/{lim.mocap_rate_hz[1]:.0f} Hz (warn/fail)")
    age_txt = f"age {age:.0f} ms" if age is not None else "age unknown (source clock not epoch)"
    if age is not None and source is None and offset_s is not None:
        age_txt += " (clock offset corrected)"
    return Result(rid, "mocap", status,
                  f"{body}: {rate:.0f} Hz, {age_txt}, largest gap {gap * 1e3:.0f} ms, at x {x:.1f} z {z:.1f} cm "
                  f"heading {math.degrees(h):.0f} deg", "; ".join(notes),
                  {"rate_hz": rate, "age_ms": age, "gap_s": gap, "x": x, "z": z, "heading_deg": math.degrees(h)})


def check_clock(session, prefix: str, lim: Limits, clock: MissionClock) -> Result:
    try:
        from mas_protocol.clock_offset import measure_offset
    except ImportError:
        return Result("-", "clock", "skip", "not done", "this build has no clock-offset exchange "
                      "(mas_protocol.clock_offset)")
    res = measure_offset(session, prefix, count=8, timeout=0.5, clock=clock)
    if not res.ok:
        return Result("-", "clock", "fail", f"no answer on {prefix}/clock/server/0",
                      f"is the state server running and reachable? {res.error}".strip())
    off, unc = res.offset * 1e3, res.uncertainty * 1e3
    status = "warn" if abs(off) > lim.clock_offset_ms else "pass"
    note = ("the clocks differ: ages are corrected by the measured offset, but synchronise the machines "
            "(chrony or PTP)") if status == "warn" else ""
    if res.error:
        status, note = _worst(status, "warn"), (note + "; " if note else "") + res.error
    return Result("-", "clock", status,
                  f"state server clock {off:+.1f} ms from this one (+/- {unc:.1f} ms, "
                  f"{len(res.samples)}/{res.sent} exchanges)", note,
                  {"offset_ms": off, "uncertainty_ms": unc})
