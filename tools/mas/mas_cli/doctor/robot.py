"""The checks over a robot's serial link (protocol/serial.md): firmware identity, round trip,
throughput, camera rate and mounting, IR readings. Durations are mission seconds."""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field

import serial

from mas_protocol import serial as ser

from .results import ORIENTATIONS, UART, WALL_SENSORS, Limits, Result, _grade, _pct, _worst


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
