"""`epuck-mas doctor`: checks a robot (or every robot of a lab file) before a mission and prints
one line per check with pass / warn / fail / skip and what was measured: firmware identity,
link round trip and throughput, camera frame rate and mounting, IR readings, the mocap body,
and the clock offset to the state server. The measured link can be saved as a HIL profile.

Times are mission time (wall x MAS_TIME_SCALE, so a time-scaled HIL reads as the lab would)."""
from __future__ import annotations

import json
import math
import statistics
import sys
import time
from dataclasses import asdict, dataclass, field

import serial

from mas_protocol import serial as ser
from mas_protocol.clock import MissionClock

UART = 11520.0                      # bytes/s: 115200 baud, 10 bits per byte (protocol/serial.md)
CHECKS = ("firmware", "link", "camera", "ir", "mocap", "clock")
ORIENTATIONS = {0: "upright", 1: "turned +90", 2: "turned -90", 3: "upside down"}
# IR sensors facing each side (protocol/frames.md: sensor 0 front right ... 7 front left).
WALL_SENSORS = {"front": (0, 7), "right": (2,), "back": (3, 4), "left": (5,)}


@dataclass
class Limits:
    """Pass / warn / fail bounds. Round trip: a poll must fit well inside the agent's 90 ms
    proximity-gap bound (agent.example.toml max_prox_gap_ms). Throughput: the thesis's link
    carries a 40x40 colour image in 0.4-0.5 s (ch. 3). Mocap age: the 0.3 s pose age limit."""
    rtt_median_ms: tuple = (45.0, 90.0)
    rtt_p99_ms: tuple = (90.0, 250.0)
    lost_fraction: tuple = (0.0, 0.05)          # warn above the first, fail above the second
    throughput_bps: tuple = (5000.0, 2500.0)    # warn below, fail below
    camera_fps: tuple = (1.5, 0.5)              # warn below, fail below
    ir_threshold: int = 235                     # agent.example.toml control thresholds
    mocap_rate_hz: tuple = (30.0, 10.0)         # warn below, fail below
    mocap_age_ms: tuple = (100.0, 300.0)
    mocap_gap_s: float = 0.5                    # tracking bridge stale_after_s
    clock_offset_ms: float = 100.0              # warn above: the clocks are not synchronised


@dataclass
class Result:
    robot: str
    check: str
    status: str                     # pass, warn, fail, skip
    figures: str
    note: str = ""
    data: dict = field(default_factory=dict)


def _grade(value: float, bounds: tuple, low_is_bad: bool = False) -> str:
    warn, fail = bounds
    if low_is_bad:
        return "fail" if value < fail else "warn" if value < warn else "pass"
    return "fail" if value > fail else "warn" if value > warn else "pass"


def _worst(*statuses: str) -> str:
    order = ("skip", "pass", "warn", "fail")
    return max(statuses, key=order.index)


def _pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(q * len(s)) - 1))]


class LinkError(RuntimeError):
    """The device hung up or could not be used."""


class RobotLink:
    """pyserial to one robot, with the client habits of protocol/serial.md: resync before
    talking, bounded waits, durations in mission seconds."""

    def __init__(self, device: str, scale: float):
        self.device, self.scale = device, scale
        try:
            self.port = serial.Serial(device, 115200, timeout=0.05, write_timeout=1.0)
        except (serial.SerialException, OSError, ValueError) as e:
            raise LinkError(f"cannot open {device}: {e}") from None

    def close(self) -> None:
        try:
            self.port.close()
        except (serial.SerialException, OSError):
            pass

    def wall(self, mission_s: float) -> float:
        return mission_s / self.scale

    def write(self, data: bytes) -> None:
        try:
            self.port.write(data)
            self.port.flush()
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"{self.device}: write failed: {e}") from None

    def read_for(self, wall_s: float, want: int | None = None, until: bytes | None = None) -> bytes:
        """Bytes that arrive within wall_s (stops early at `want` bytes or once `until` is seen)."""
        end, buf = time.monotonic() + wall_s, b""
        while True:
            left = end - time.monotonic()
            if left <= 0 or (want is not None and len(buf) >= want) or (until and until in buf):
                return buf
            try:
                self.port.timeout = min(left, 0.05)
                buf += self.port.read(max(1, (want - len(buf)) if want else 4096))
            except (serial.SerialException, OSError) as e:
                raise LinkError(f"{self.device}: read failed (device hung up?): {e}") from None

    def resync(self) -> None:
        """serial.md section 7 (with the stream stop our hosts append), then drop what came."""
        self.write(ser.RESYNC_STOP)
        self.read_for(self.wall(0.05) + 0.05)
        self.port.reset_input_buffer()

    def ascii(self, cmd: str, lines: int = 1, timeout_s: float = 1.0, optional: int = 0) -> list[str] | None:
        """The reply lines of one ASCII command (None when they do not come in time), and up to
        `optional` more lines if they follow within 0.2 s (V's "HW version" line)."""
        self.write(ser.encode_ascii(cmd))
        prefix = cmd.lower().encode() + b","
        data, end, more_until = b"", time.monotonic() + self.wall(timeout_s) + 0.2, None
        while True:
            now = time.monotonic()
            at = data.find(prefix)
            have = data[at:].split(b"\r\n")[:-1] if at >= 0 else []
            if len(have) >= lines + optional or (more_until and now >= more_until):
                return [h.decode("latin-1") for h in have[:lines + optional]]
            if len(have) >= lines and more_until is None:
                if not optional:
                    return [h.decode("latin-1") for h in have[:lines]]
                more_until = now + self.wall(0.2) + 0.05
            if now >= end and more_until is None:
                return None
            data += self.read_for(0.02)

    def transact(self, request: bytes, reply_bytes: int, timeout_s: float) -> tuple[bytes | None, float]:
        """One binary batch: (reply or None when short, round trip in mission s)."""
        t0 = time.monotonic()
        self.write(request)
        data = self.read_for(self.wall(timeout_s), want=reply_bytes)
        dt = (time.monotonic() - t0) * self.scale
        return (data[:reply_bytes] if len(data) >= reply_bytes else None), dt


# ------------------------------------------------------------------ the robot checks
@dataclass
class Firmware:
    kind: str
    version: str
    hw: str
    streaming: bool


def identify(v_line: str) -> tuple[str, str]:
    """(kind, version text) from a `v,...` line, as the agent host tells firmwares apart
    (protocol/cpp serial_ascii.cpp identify)."""
    v = v_line[2:]
    if "epuck-mas" in v:
        return "ours", v
    if "(Webots)" in v:
        return "Webots", v
    if "GCtronic" in v:
        return "GCtronic", v
    if v.startswith("Version "):
        return "BTcom", v
    return "unknown", v


def check_firmware(link: RobotLink, rid: str) -> tuple[Result, Firmware | None]:
    link.resync()
    lines = link.ascii("V", 1, timeout_s=1.5, optional=1)
    if not lines:
        return Result(rid, "firmware", "fail", f"no answer to V on {link.device} within 1.5 s",
                      "is the robot switched on, paired and running sercom (stock GCtronic firmware: "
                      "selector 3)?"), None
    hw_line = lines[1] if len(lines) > 1 else ""
    hw = hw_line[len("HW version: "):] if hw_line.startswith("HW version: ") else "-"
    kind, version = identify(lines[0])
    streaming = kind == "ours" and not version.startswith("Version 1.0.")
    fw = Firmware(kind, version, hw, streaming)
    figures = f"{version} (HW {hw})"
    data = {"kind": kind, "version": version, "hw": hw, "streaming": streaming}
    if kind != "ours":
        note = ("stock firmware: no command watchdog (a host that dies leaves its robot driving) and no "
                "streaming (images are polled)") if kind != "unknown" else "not a sercom version line"
        return Result(rid, "firmware", "warn", figures, note, data), fw
    w = link.ascii("#W", 1)
    e = link.ascii("#E", 1)
    try:
        wd = ser.decode_ascii_reply((w[0] + "\r\n").encode("latin-1")).values if w else None
        errs = ser.decode_ascii_reply((e[0] + "\r\n").encode("latin-1")).values if e else None
    except ser.SerialError:
        wd = errs = None
    if wd is None or errs is None:
        return Result(rid, "firmware", "fail", figures, "our firmware did not answer #W / #E "
                      "(extensions, protocol/serial.md 5.2-5.3)", data), fw
    data.update(watchdog_ms=wd[0], watchdog_trips=wd[1], errors=dict(zip(
        ("rx_overflow", "line_too_long", "unknown", "reply_overflow"), errs)))
    figures += f"; watchdog {wd[0]} ms, {wd[1]} trips; errors {'/'.join(map(str, errs))}"
    if not streaming:
        return Result(rid, "firmware", "warn", figures, "firmware 1.0: no streaming; flash 1.1 or later",
                      data), fw
    return Result(rid, "firmware", "pass", figures, "", data), fw


@dataclass
class LinkFigures:
    rtts: list = field(default_factory=list)        # mission s, proximity polls answered
    lost: int = 0
    image_times: list = field(default_factory=list)
    image_bytes: int = 0
    images: list = field(default_factory=list)


def measure_round_trip(link: RobotLink, n: int, lf: LinkFigures) -> None:
    req = ser.encode_batch(["N"])
    in_a_row = 0
    for _ in range(n):
        rep, dt = link.transact(req, 16, timeout_s=0.5)
        if rep is None:
            lf.lost += 1
            in_a_row += 1
            if in_a_row >= 5 or lf.lost > n // 5:
                break                  # the verdict is clear; do not wait out every timeout
            link.resync()
            continue
        in_a_row = 0
        lf.rtts.append(dt)


def check_round_trip(link: RobotLink, rid: str, n: int, lim: Limits, lf: LinkFigures) -> Result:
    link.resync()
    measure_round_trip(link, n, lf)
    asked = len(lf.rtts) + lf.lost
    lost = lf.lost / asked
    if len(lf.rtts) < 2:
        return Result(rid, "round trip", "fail", f"{len(lf.rtts)}/{asked} proximity requests answered",
                      "the link loses almost every reply", {"answered": len(lf.rtts), "asked": asked})
    med, p99 = statistics.median(lf.rtts) * 1e3, _pct(lf.rtts, 0.99) * 1e3
    status = _worst(_grade(med, lim.rtt_median_ms), _grade(p99, lim.rtt_p99_ms),
                    "fail" if lost > lim.lost_fraction[1] else "warn" if lost > lim.lost_fraction[0] else "pass")
    note = ""
    if status != "pass":
        note = (f"agent polls need well under {lim.rtt_median_ms[1]:.0f} ms; bounds: median "
                f"{lim.rtt_median_ms[0]:.0f}/{lim.rtt_median_ms[1]:.0f} ms, p99 {lim.rtt_p99_ms[0]:.0f}/"
                f"{lim.rtt_p99_ms[1]:.0f} ms (warn/fail)")
        if lf.lost:
            note += f"; {lf.lost} replies lost (bad Bluetooth link, or too far away?)"
    return Result(rid, "round trip", status,
                  f"median {med:.1f} ms, p99 {p99:.1f} ms, {len(lf.rtts)}/{asked} answered (proximity)", note,
                  {"median_ms": med, "p99_ms": p99, "answered": len(lf.rtts), "asked": asked})


def check_throughput(link: RobotLink, rid: str, n: int, lim: Limits, lf: LinkFigures) -> Result:
    link.resync()
    i = link.ascii("I", 1)
    try:
        cam = ser.camera_params(ser.decode_ascii_reply((i[0] + "\r\n").encode("latin-1"))) if i else None
    except ser.SerialError:
        cam = None
    if cam is None:
        return Result(rid, "throughput", "fail", "no answer to I (camera parameters)", "")
    want = 3 + cam.size
    req = ser.encode_batch(["I"])
    for _ in range(n):
        rep, dt = link.transact(req, want, timeout_s=max(2.0, 4 * want / UART))
        if rep is None:
            lf.lost += 1
            link.resync()
            continue
        lf.image_times.append(dt)
        lf.images.append(ser.decode_bin_reply(rep, "I", cam)[0][1])
    lf.image_bytes = want
    if not lf.image_times:
        return Result(rid, "throughput", "fail", f"0/{n} images of {want} bytes arrived", "")
    t = statistics.median(lf.image_times)
    bps = want / t
    status = _grade(bps, lim.throughput_bps, low_is_bad=True)
    if len(lf.image_times) < n:
        status = _worst(status, "warn")
    note = "" if status == "pass" else (f"bounds {lim.throughput_bps[0]:.0f}/{lim.throughput_bps[1]:.0f} B/s "
                                        "(warn/fail); the thesis's link: ~9 KB/s")
    return Result(rid, "throughput", status,
                  f"{bps:.0f} B/s, {t:.3f} s per {cam.width}x{cam.height} image ({want} bytes, "
                  f"{len(lf.image_times)}/{n} arrived)", note,
                  {"bytes_per_s": bps, "image_s": t, "image_bytes": want})


def _flat(img: ser.Image) -> bool:
    a = img.array().astype(float)
    return float(a.std()) < 1.0


def _stream_frames(link: RobotLink, seconds: float) -> tuple[dict | None, list, float]:
    """Stream at 20 Hz with the camera for `seconds`: (first info packet fields, frames, s)."""
    rx = ser.StreamReceiver()
    link.write(ser.stream_command(20, ser.ST_PROX | ser.ST_STEPS | ser.ST_CAMERA))
    info, frames, buf, expect = None, [], bytearray(), 0
    t0 = None
    end = time.monotonic() + link.wall(seconds + 0.5)
    while time.monotonic() < end:
        for p in rx.feed(link.read_for(0.02)):
            f = p.fields()
            if p.type == ser.ST_INFO and info is None:
                info, t0 = f, time.monotonic()
                end = t0 + link.wall(seconds)
            elif p.type == ser.ST_IMAGE and info is not None:
                if f["offset"] == 0:
                    buf, expect = bytearray(), 0
                if f["offset"] != expect:
                    buf, expect = bytearray(), -1          # lost a chunk: wait for the next frame
                    continue
                buf += p.payload[2:]
                expect = len(buf)
                if len(buf) == info["frame_bytes"]:
                    frames.append(ser.decode_bin_reply(bytes(buf), "I")[0][1])
                    buf, expect = bytearray(), -1
    elapsed = (time.monotonic() - t0) * link.scale if t0 else 0.0
    link.write(ser.stream_command(0, 0))
    link.read_for(link.wall(0.3) + 0.05)
    link.resync()
    return info, frames, elapsed


def check_camera(link: RobotLink, rid: str, fw: Firmware, seconds: float, lim: Limits, lf: LinkFigures,
                 expect_orientation: int | None) -> Result:
    if fw.streaming:
        link.resync()
        info, frames, elapsed = _stream_frames(link, seconds)
        if info is None:
            return Result(rid, "camera", "fail", "no stream info packet after -'s'", "the firmware did not stream")
        orient = info["orientation"]
        fps = len(frames) / elapsed if elapsed > 0 else 0.0
        how = f"{len(frames)} in {elapsed:.1f} s, streamed at 20 Hz"
    else:
        frames = lf.images
        fps = 1.0 / statistics.median(lf.image_times) if lf.image_times else 0.0
        how = f"polled, {len(frames)} images"
        orient = None
    data = {"fps": fps, "frames": len(frames), "orientation": orient}
    mount = ORIENTATIONS.get(orient, f"orientation {orient}") if orient is not None else "mounting not reported"
    status = _grade(fps, lim.camera_fps, low_is_bad=True)
    notes = []
    if status != "pass":
        notes.append(f"bounds {lim.camera_fps[0]}/{lim.camera_fps[1]} frames/s (warn/fail)")
    if frames and all(_flat(f) for f in frames):
        status = "fail"
        px = frames[-1].pixel(0)
        notes.append(f"every frame is one flat colour (pixel value {px:#06x}): camera dead, disconnected or covered")
        data["flat"] = True
    if orient is None:
        notes.append("stock firmware does not report the camera mounting; the agent host assumes upright")
    elif expect_orientation is not None and orient != expect_orientation:
        status = "fail"
        notes.append(f"expected {ORIENTATIONS.get(expect_orientation)}: the firmware reports "
                     f"{ORIENTATIONS.get(orient)} (HW version word wrong, or the camera is mounted differently)")
    elif expect_orientation is None and orient != 0:
        status = _worst(status, "warn")
        notes.append("the agent host turns these frames upright; check that the camera really is mounted so "
                     "(--camera-orientation N states what you expect)")
    return Result(rid, "camera", status, f"{fps:.1f} frames/s ({how}), {mount}", "; ".join(notes), data)


def _read_prox(link: RobotLink, n: int) -> list[int] | None:
    """Per-sensor median of n proximity readings (calibrated as the robot reports them)."""
    req, got = ser.encode_batch(["N"]), []
    for _ in range(n):
        rep, _ = link.transact(req, 16, timeout_s=0.5)
        if rep is not None:
            got.append(ser.decode_bin_reply(rep, "N")[0][1])
        else:
            link.resync()
        time.sleep(link.wall(0.03))
    if len(got) < n // 2:
        return None
    return [int(statistics.median(g[s] for g in got)) for s in range(8)]


def _ask(prompt: str) -> bool:
    """The user placed the robot and pressed Enter (False when stdin is closed)."""
    try:
        input(prompt)
        return True
    except EOFError:
        return False


def check_ir(link: RobotLink, rid: str, lim: Limits, wall: str | None, interactive: bool) -> list[Result]:
    link.resync()
    thr = lim.ir_threshold
    out = []
    if interactive and not _ask(f"robot {rid}: put it in open space (nothing within 10 cm) and press Enter "):
        return [Result(rid, "ir open", "skip", "not done", "--interactive, but stdin is closed")]
    vals = _read_prox(link, 12)
    if vals is None:
        return [Result(rid, "ir open", "fail", "proximity readings did not arrive", "")]
    high = [s for s, v in enumerate(vals) if v >= thr]
    raised = [s for s, v in enumerate(vals) if thr / 2 <= v < thr]
    status = "fail" if high else "warn" if raised else "pass"
    note = ""
    if high:
        note = (f"sensor{'s' if len(high) > 1 else ''} {', '.join(map(str, high))} read{'' if len(high) > 1 else 's'} "
                f"at or above the obstacle threshold {thr} in open space: something within a few cm, or a faulty "
                "sensor (the start-up calibration would hide it and leave the sensor blind)")
    elif raised:
        note = f"sensors {', '.join(map(str, raised))} above half the threshold {thr}: high offset or something near"
    out.append(Result(rid, "ir open", status, "sensors 0-7: " + " ".join(map(str, vals)), note,
                      {"values": vals, "threshold": thr}))
    if wall is None and not interactive:
        out.append(Result(rid, "ir wall", "skip", "not done", "put the robot against a wall and give --wall "
                          "front|back|left|right, or run with --interactive"))
        return out
    side = wall or "front"
    if interactive and not _ask(f"robot {rid}: put its {side} against a wall (touching) and press Enter "):
        out.append(Result(rid, "ir wall", "skip", "not done", "--interactive, but stdin is closed"))
        return out
    wvals = _read_prox(link, 12)
    if wvals is None:
        out.append(Result(rid, "ir wall", "fail", "proximity readings did not arrive", ""))
        return out
    facing = WALL_SENSORS[side]
    low = [s for s in facing if wvals[s] < thr]
    out.append(Result(rid, "ir wall", "fail" if low else "pass",
                      f"{side} against a wall: sensors 0-7: " + " ".join(map(str, wvals)),
                      (f"sensor{'s' if len(low) > 1 else ''} {', '.join(map(str, low))} facing the wall "
                       f"read below the threshold {thr}: not against the wall, or a dead sensor") if low else "",
                      {"values": wvals, "side": side, "facing": list(facing)}))
    return out


# ------------------------------------------------------------------ mocap and clock
def check_mocap(rid: str, body: str, source: str | None, frame: dict, session, prefix: str, robot_id: int,
                seconds: float, lim: Limits, clock: MissionClock) -> Result:
    """From the mocap source directly (URL, the frame as the bridge would apply it) or, with a
    bus session, the poses the tracking bridge publishes for robot_id."""
    got: list[tuple[float, float, float, float, float]] = []     # (recv mono, age s|nan, x, z, heading)
    if source is not None:
        from mas_protocol.rejects import RejectCounter
        from tracking_bridge.config import BridgeConfig
        from tracking_bridge.sources import SourceUrlError, open_sources
        import logging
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
                got.append((time.monotonic(), clock.now() - p.stamp, p.x, p.z, p.heading))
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
    if age is not None:
        status = _worst(status, _grade(age, lim.mocap_age_ms))
        if age > lim.mocap_age_ms[0]:
            notes.append(f"poses {age:.0f} ms old when they arrive (bounds {lim.mocap_age_ms[0]:.0f}/"
                         f"{lim.mocap_age_ms[1]:.0f} ms): latency, or clocks not synchronised")
    if rate < lim.mocap_rate_hz[0]:
        notes.append(f"bounds {lim.mocap_rate_hz[0]:.0f}/{lim.mocap_rate_hz[1]:.0f} Hz (warn/fail)")
    age_txt = f"age {age:.0f} ms" if age is not None else "age unknown (source clock not epoch)"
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


# ------------------------------------------------------------------ the measured link as a profile
def link_profile(lf: LinkFigures, device: str):
    """A HIL link profile (sim/hil_stub/hil_stub/robot/profiles.py) from what was measured:
    latency from the proximity round trips (2 + 16 bytes on the wire), jitter from their
    spread (two packet latencies per round trip), throughput from the polled images. Packet
    and buffer sizes cannot be seen from here: the bluetooth profile's are kept."""
    from hil_stub.robot.profiles import PROFILES, LinkProfile
    if len(lf.rtts) < 5 or not lf.image_times:
        return None
    med = statistics.median(lf.rtts)
    latency = max(0.0, (med - 18 / UART) / 2)
    spread = (_pct(lf.rtts, 0.84) - _pct(lf.rtts, 0.16)) / 2
    jitter = spread / math.sqrt(2)
    t_img = statistics.median(lf.image_times)
    radio = t_img - 2 / UART - 2 * latency
    thr = min(UART, lf.image_bytes / radio) if radio > lf.image_bytes / UART else UART
    bt = PROFILES["bluetooth"]
    src = (f"measured by epuck-mas doctor on {device}, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC: "
           f"median round trip {med * 1e3:.1f} ms over {len(lf.rtts)} proximity polls, {t_img:.3f} s per "
           f"{lf.image_bytes}-byte image; packet and buffer sizes from the bluetooth profile (not measurable)")
    return LinkProfile("measured", throughput=round(thr, 1), latency_ms=round(latency * 1e3, 2),
                       jitter_ms=round(jitter * 1e3, 2), packet_bytes=bt.packet_bytes,
                       buffer_bytes=bt.buffer_bytes, source=src)


def write_profile(prof, path: str) -> None:
    import tomli_w
    from hil_stub.robot.profiles import load_profile
    body = {k: getattr(prof, k) for k in ("throughput", "latency_ms", "jitter_ms", "packet_bytes",
                                          "buffer_bytes", "source")}
    with open(path, "w", encoding="utf-8") as f:
        f.write("# HIL link profile: python -m hil_stub --link-profile " + path + "\n" + tomli_w.dumps(body))
    load_profile(path)                       # what the HIL will load: fail here, not there


# ------------------------------------------------------------------ running it
@dataclass
class Target:
    rid: str
    device: str
    body: str
    robot_id: int
    expect_orientation: int | None = None


def check_robot(t: Target, args, lim: Limits, clock: MissionClock, session, mocap: tuple | None) -> list[Result]:
    want = set(args.checks)
    out: list[Result] = []
    say = (lambda msg: None) if args.quiet else (lambda msg: print(f"robot {t.rid}: {msg}", file=sys.stderr, flush=True))
    link = fw = None
    lf = LinkFigures()
    robot_checks = want & {"firmware", "link", "camera", "ir"}
    if robot_checks:
        say(f"firmware on {t.device}")
        try:
            link = RobotLink(t.device, clock.scale)
            r, fw = check_firmware(link, t.rid)
        except LinkError as e:
            r = Result(t.rid, "firmware", "fail", str(e), "is the robot paired and its RFCOMM device bound?")
        out.append(r)
    try:
        if fw is None:
            for c in sorted(robot_checks - {"firmware"}, key=CHECKS.index):
                out.append(Result(t.rid, c, "skip", "not done", "no firmware answer"))
        else:
            if "link" in want or "camera" in want and not fw.streaming or args.save_profile:
                say(f"round trip ({args.requests} proximity polls) and throughput ({args.images} images)")
                out.append(check_round_trip(link, t.rid, args.requests, lim, lf))
                out.append(check_throughput(link, t.rid, args.images, lim, lf))
                if "link" not in want:
                    out = out[:-2]
            if "camera" in want:
                say("camera")
                out.append(check_camera(link, t.rid, fw, args.camera_seconds, lim, lf, t.expect_orientation))
            if "ir" in want:
                say("IR")
                out += check_ir(link, t.rid, lim, args.wall, args.interactive)
    except LinkError as e:
        out.append(Result(t.rid, "link", "fail", str(e), "the device went away during the checks"))
    finally:
        if link:
            link.close()
    if "mocap" in want:
        if mocap is None and session is None:
            out.append(Result(t.rid, "mocap", "skip", "not done", "give --mocap URL (or --connect for the bus)"))
        else:
            say("mocap")
            src, frame = mocap if mocap else (None, {})
            out.append(check_mocap(t.rid, t.body, src, frame, session, args.prefix, t.robot_id,
                                   args.mocap_seconds, lim, clock))
    if args.save_profile:
        prof = link_profile(lf, t.device)
        path = args.save_profile.replace("{id}", t.rid)
        if prof is None:
            out.append(Result(t.rid, "profile", "fail", "not saved", "too few answers to measure the link"))
        else:
            try:
                write_profile(prof, path)
                out.append(Result(t.rid, "profile", "pass", f"saved {path}: latency {prof.latency_ms:g} ms, jitter "
                                  f"{prof.jitter_ms:g} ms, {prof.throughput:g} B/s", "", asdict(prof)))
            except (OSError, ValueError) as e:
                out.append(Result(t.rid, "profile", "fail", f"not saved: {e}", ""))
    return out


def render(results: list[Result]) -> str:
    rows = [("robot", "check", "result", "measured")] + [(r.robot, r.check, r.status.upper() if r.status in
                                                          ("warn", "fail") else r.status, r.figures) for r in results]
    w = [max(len(row[k]) for row in rows) for k in range(3)]
    lines = []
    for i, row in enumerate(rows):
        lines.append("  ".join(c.ljust(w[k]) for k, c in enumerate(row[:3])) + "  " + row[3])
        if i and results[i - 1].note and results[i - 1].status != "pass":
            lines.append(" " * (sum(w) + 6) + "-> " + results[i - 1].note)
    return "\n".join(lines)


def _frame(preset: str | None, arena: str | None, origin, rotation) -> dict:
    f = {}
    if preset:
        f["preset"] = preset
    if arena:
        f["arena_cm"] = tuple(float(v) for v in arena.lower().split("x"))
    if origin is not None:
        f["offset_cm"] = tuple(float(v) for v in origin)
    if rotation is not None:
        f["rotation_deg"] = float(rotation)
    return f


def _source_for(urls: list[str], body: str) -> str:
    """The lab file's source that names this body (a VRPN URL's trackers), else the first
    (NatNet and name-less VRPN URLs stream every body)."""
    for u in urls:
        names = u.partition("://")[2].rpartition("@")[0]
        if u.startswith("vrpn://") and body in names.split(","):
            return u
    return urls[0]


def run(args) -> int:
    from . import components as C
    lim = Limits(ir_threshold=args.ir_threshold)
    bad = [c for c in args.checks if c not in CHECKS]
    if bad:
        print(f"epuck-mas doctor: unknown check {bad[0]!r} (checks: {', '.join(CHECKS)})", file=sys.stderr)
        return 2
    if args.requests < 2 or args.images < 1 or not args.camera_seconds > 0 or not args.mocap_seconds > 0:
        print("epuck-mas doctor: --requests >= 2, --images >= 1, --camera-seconds and --mocap-seconds > 0",
              file=sys.stderr)
        return 2
    try:
        clock = MissionClock()
    except ValueError as e:
        print(f"epuck-mas doctor: {e}", file=sys.stderr)
        return 2
    endpoint, zconf, mocap = args.connect, args.zenoh_config, None
    try:
        if args.lab:
            lab = C.load_lab_file(args.lab)
            targets = [Target(str(r["id"]), r["device"], r.get("body", f"epuck{r['id']}"), r["id"],
                              r.get("camera_orientation")) for r in lab["robots"]]
            m = lab["mocap"]
            srcs = m["source"] if isinstance(m["source"], list) else [m["source"]]
            mocap = (srcs, _frame(m.get("preset", "motive-yup"), None, m.get("origin_cm"), m.get("rotation_deg")))
            endpoint = endpoint or lab["zenoh"].get("endpoint")
            zconf = zconf or lab["zenoh"].get("config")
        else:
            targets = [Target(str(args.robot_id), args.device, args.body or f"epuck{args.robot_id}", args.robot_id,
                              args.camera_orientation)]
            if args.mocap:
                mocap = ([args.mocap], _frame(args.preset, args.arena, args.origin.split(",") if args.origin
                                              else None, args.rotation_deg))
        if mocap:
            from tracking_bridge.config import BridgeConfig
            BridgeConfig(frame=dict(mocap[1])).transform()
    except (OSError, ValueError) as e:
        print(f"epuck-mas doctor: {args.lab or 'mocap frame'}: {e}", file=sys.stderr)
        return 2
    if args.save_profile and len(targets) > 1 and "{id}" not in args.save_profile:
        print("epuck-mas doctor: several robots: put {id} in the --save-profile name", file=sys.stderr)
        return 2
    session, results = None, []
    if endpoint or zconf:
        try:
            from mas_protocol import zsession
            session = zsession.open_client(endpoint or zsession.DEFAULT_ENDPOINT, zconf)
        except Exception as e:            # zenoh raises its own error types
            results.append(Result("-", "bus", "fail", f"cannot connect to {endpoint or zconf}: {e}", ""))
    try:
        for t in targets:
            mt = None
            if mocap:
                mt = (_source_for(mocap[0], t.body), mocap[1])
            results += check_robot(t, args, lim, clock, session, mt)
        if "clock" in args.checks:
            if session is None:
                results.append(Result("-", "clock", "skip", "not done", "give --connect ENDPOINT (the state "
                                      "server's bus) to measure the clock offset"))
            else:
                results.append(check_clock(session, args.prefix, lim, clock))
    finally:
        if session is not None:
            session.close()
    print(render(results), flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump([asdict(r) for r in results], f, indent=1)
    return 1 if any(r.status == "fail" for r in results) else 0


def add_parser(sub) -> None:
    d = sub.add_parser("doctor", help="check robots before a mission: firmware, link, camera, IR, mocap, clock",
                       description="Check one robot (--device) or every robot of a lab file (--lab) and print "
                       "pass / warn / fail per check with the measured figures. Exit status 1 when any check fails.")
    g = d.add_mutually_exclusive_group(required=True)
    g.add_argument("--device", help="the robot's serial device (/dev/rfcommN, or a HIL pty)")
    g.add_argument("--lab", metavar="LAB_TOML", help="check every robot of this lab file (mocap and Zenoh from it)")
    d.add_argument("--robot-id", type=int, default=1, help="robot id (bus poses, table; default 1)")
    d.add_argument("--body", help="mocap rigid-body name (default epuck<id>)")
    d.add_argument("--mocap", metavar="URL", help="mocap source, as the tracking bridge takes it (vrpn://NAME@host:port, "
                   "natnet://host); without it, poses come from the bus when --connect is given")
    d.add_argument("--preset", default="motive-yup", help="mocap frame preset (motive-yup, zup, sim)")
    d.add_argument("--arena", metavar="WxL", help="arena size in cm (the sim preset; default 120x240)")
    d.add_argument("--origin", metavar="X,Z", help="arena origin offset, cm")
    d.add_argument("--rotation-deg", type=float, help="mocap frame rotation about the up axis")
    d.add_argument("--connect", metavar="ENDPOINT", help="Zenoh endpoint of the state server (clock offset, bus poses)")
    d.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config instead of --connect")
    d.add_argument("--prefix", default="mas", help="Zenoh key prefix (default mas)")
    d.add_argument("--checks", type=lambda s: [c.strip() for c in s.split(",") if c.strip()], default=list(CHECKS),
                   help=f"comma-separated subset of {','.join(CHECKS)} (default all)")
    d.add_argument("--requests", type=int, default=50, help="proximity polls for the round trip (default 50)")
    d.add_argument("--images", type=int, default=4, help="polled images for the throughput (default 4)")
    d.add_argument("--camera-seconds", type=float, default=3.0, help="seconds of streamed frames (default 3)")
    d.add_argument("--mocap-seconds", type=float, default=2.0, help="seconds of mocap poses (default 2)")
    d.add_argument("--ir-threshold", type=int, default=235, help="proximity obstacle threshold (default 235)")
    d.add_argument("--wall", choices=sorted(WALL_SENSORS), help="the robot stands with this side against a wall: "
                   "the sensors facing it must read above the threshold")
    d.add_argument("--interactive", action="store_true", help="ask the user to place the robot for the IR checks")
    d.add_argument("--camera-orientation", type=int, choices=sorted(ORIENTATIONS),
                   help="expected camera mounting (0 upright, 1 turned +90, 2 turned -90, 3 upside down)")
    d.add_argument("--save-profile", metavar="FILE", help="write the measured link as a HIL profile file "
                   "(python -m hil_stub --link-profile FILE); {id} is replaced by the robot id")
    d.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    d.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    d.set_defaults(func=run)
