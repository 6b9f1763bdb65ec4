"""What the doctor's checks share: the pass / warn / fail bounds, one result line, grading."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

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

