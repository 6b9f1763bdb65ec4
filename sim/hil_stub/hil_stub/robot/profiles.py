"""Link profiles: what lies between a robot's UART (115200 8N1) and the host. `ideal` is a bare
wire; `bluetooth` models the e-puck's Bluetooth SPP radio; a profile file holds figures measured
on a real robot (`epuck-mas doctor` writes one). The native world's link (hil_stub.native)
applies the profile: packets of up to `packet_bytes` at `throughput` bytes/s, each arriving
`latency_ms` (+ gaussian `jitter_ms`) after its last byte left, and a robot-side buffer of
`buffer_bytes` that makes the UART wait when full.

Where the bluetooth figures come from:
- throughput 8000 B/s: the thesis (ch. 3) gives the real e-puck's Bluetooth capacity as "on the
  order of 9 kilo[bytes] per second, roughly a color 52x39 image delivered at 2 Hz" (8.1 KB/s)
  and 400 to 500 ms per 40x40 colour image (3203 bytes on the wire); 8000 B/s with the latency
  below gives 0.43 s per polled image on average (LinkProfile.image_seconds).
- latency 15 ms one way, jitter 8 ms: not measured here; typical of Bluetooth SPP (ACL packets
  scheduled in 0.625 ms slots, RFCOMM credit flow) and chosen so that a polled 40x40 image takes
  0.4 to 0.5 s as the thesis measured. Measure yours with `epuck-mas doctor --save-profile`.
- packet 127 bytes (an RFCOMM frame's default payload), buffer 1024 bytes: guesses; they shape
  bursts, not the mean rate."""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path


@dataclass(frozen=True)
class LinkProfile:
    name: str
    throughput: float = math.inf     # bytes per sim second over the radio, each way (inf: none)
    latency_ms: float = 0.0          # one way, per radio packet
    jitter_ms: float = 0.0           # std of the per-packet latency
    packet_bytes: int = 127
    buffer_bytes: int = 1024
    source: str = ""

    @property
    def radio(self) -> bool:
        return math.isfinite(self.throughput)

    def image_seconds(self, reply_bytes: int = 3203, request_bytes: int = 2) -> float:
        """Mean time of one polled transaction (request out, reply back), sim s."""
        uart = 11520.0
        if not self.radio:
            return (request_bytes + reply_bytes) / uart
        wire = max(reply_bytes / self.throughput, reply_bytes / uart)
        return request_bytes / uart + 2 * self.latency_ms / 1000.0 + wire


    def stream_frame_seconds(self, sensor_hz: float = 20.0, frame_bytes: int = 3203,
                             sensor_packet_bytes: int = 28) -> float:
        """Time per 40x40 RGB565 frame when the robot streams (serial.md section 9): the wire
        left beside `sensor_hz` sensor packets, at the slower of the UART and the radio."""
        rate = min(11520.0, self.throughput)
        return frame_bytes / max(rate - sensor_hz * sensor_packet_bytes, 1.0)


PROFILES = {
    "ideal": LinkProfile("ideal", source="a bare 115200 8N1 wire"),
    "bluetooth": LinkProfile("bluetooth", throughput=8000.0, latency_ms=15.0, jitter_ms=8.0,
                             packet_bytes=127, buffer_bytes=1024,
                             source="thesis ch. 3 (~9 KB/s, 0.4-0.5 s per 40x40 colour image); latency, "
                                    "packet and buffer are guesses (see hil_stub/robot/profiles.py)"),
}
_KEYS = {f.name for f in fields(LinkProfile)} - {"name"}


class ProfileError(ValueError):
    pass


def load_profile(spec: str, base_dir: Path | None = None) -> LinkProfile:
    """A profile by name (ideal, bluetooth) or from a TOML file with the LinkProfile keys
    (unknown keys are rejected, naming the key)."""
    if spec in PROFILES:
        return PROFILES[spec]
    p = Path(spec)
    if base_dir is not None and not p.is_absolute():
        p = base_dir / p
    if not p.is_file():
        raise ProfileError(f"link profile {spec!r}: not one of {', '.join(PROFILES)} and no such file")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ProfileError(f"link profile {p}: {e}") from None
    bad = sorted(set(data) - _KEYS)
    if bad:
        raise ProfileError(f"link profile {p}: unknown key {bad[0]!r}")
    prof = LinkProfile(p.stem, source=f"measured: {p.name}")
    for k, v in data.items():
        want = str if k == "source" else (int if k in ("packet_bytes", "buffer_bytes") else float)
        if want is str:
            if not isinstance(v, str):
                raise ProfileError(f"link profile {p}: {k} must be a string")
        elif isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ProfileError(f"link profile {p}: {k} must be a number")
        elif want is int and float(v) != int(v):
            raise ProfileError(f"link profile {p}: {k} must be an integer")
        prof = replace(prof, **{k: want(v)})
    if not (prof.throughput > 0) or prof.latency_ms < 0 or prof.jitter_ms < 0 \
            or prof.packet_bytes < 1 or prof.buffer_bytes < 1:
        raise ProfileError(f"link profile {p}: throughput > 0, latency_ms and jitter_ms >= 0, "
                           "packet_bytes and buffer_bytes >= 1")
    return prof


def save_profile(prof: LinkProfile, path: Path) -> None:
    lines = [f"# link profile {prof.name}: {prof.source}"]
    for k in ("throughput", "latency_ms", "jitter_ms", "packet_bytes", "buffer_bytes"):
        lines.append(f"{k} = {getattr(prof, k)!r}")
    lines.append(f"source = {prof.source!r}".replace("'", '"'))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
