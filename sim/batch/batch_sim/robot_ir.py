"""A world robot's own IR and wheels as the full stack sees them, for the batch: its sensors'
`ir_gains` and `ir_offsets` (world robots[]), the firmware's reading (ambient minus lit,
saturating at the ambient level, epk_sensors.c) and its K calibration, the agent host's start-up
calibration read-back and its `ir.offsets` subtraction, and the agent-host keys of robots[].agent
that shape what the controller gets (ir.*, wheel.factors, avoidance.thresholds). Other agent
keys are refused with their name: the batch does not run an agent host, and would otherwise
ignore them silently."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

CAL_SAMPLES = 64          # readings per sensor the firmware's K averages (epk.h EPK_CAL_SAMPLES)


def _lround(x: float) -> int:
    """C's lround: halves away from zero (Python's round() goes to even)."""
    return int(math.copysign(math.floor(abs(x) + 0.5), x))

# (section, key) of robots[].agent the batch models; what the agent host does with each:
AGENT_KEYS = {
    ("ir", "calibrate"): "K at start-up in open space, then the read-back means become ir.offsets",
    ("ir", "offsets"): "subtracted from each reading before the controller (clamped at 0)",
    ("ir", "samples"): "readings averaged after K for the read-back",
    ("wheel", "factors"): "commanded left, right speeds multiplied by these, clamped to +-1000",
    ("avoidance", "thresholds"): "the controller's per-sensor obstacle thresholds",
}


@dataclass
class RobotIr:
    gains: tuple = (1.0,) * 8
    offsets: tuple = (0,) * 8          # the sensors' own bias (world), ADC counts
    calibrate: bool = True             # agent ir.calibrate (the agent host's default)
    host_offsets: list = field(default_factory=lambda: [0] * 8)   # agent ir.offsets
    samples: int = 16                  # agent ir.samples
    wheel_factors: tuple = (1.0, 1.0)
    thresholds: list | None = None     # agent avoidance.thresholds; None: the controller's
    k: list = field(default_factory=lambda: [0] * 8)              # the firmware's K means

    def firmware(self, readings) -> list[int]:
        """What the firmware streams as prox for (ambient, reflected) per sensor: the host port
        hands the firmware round(reflected x gain) + offset clamped to 12 bits (as the HIL's
        world does), the lit reading is ambient minus that (never below 0), prox = ambient - lit
        minus the K means, clamped at 0."""
        out = []
        for i, (amb, refl) in enumerate(readings):
            r = min(4095, max(0, _lround(refl * self.gains[i]) + self.offsets[i]))
            raw = min(_lround(amb), r)
            out.append(max(0, raw - self.k[i]))
        return out

    def controller(self, readings) -> list[int]:
        """The controller's input: the firmware's prox minus the host's ir.offsets, clamped at 0."""
        return [max(0, p - o) for p, o in zip(self.firmware(readings), self.host_offsets)]

    def start_up(self, read) -> None:
        """The agent host's start-up calibration with the robot at its start pose: K (the firmware
        averages CAL_SAMPLES readings per sensor, integer division), then `samples` readings
        read back, whose rounded means replace ir.offsets. read() gives one noisy reading."""
        if not self.calibrate:
            return
        raw = [0] * 8
        for _ in range(CAL_SAMPLES):
            for i, p in enumerate(self.firmware(read())):
                raw[i] += p
        self.k = [int(s / CAL_SAMPLES) for s in raw]
        after = [0.0] * 8
        for _ in range(self.samples):
            for i, p in enumerate(self.firmware(read())):
                after[i] += p / self.samples
        self.host_offsets = [_lround(max(0.0, a)) for a in after]

    def wheels(self, left: float, right: float) -> tuple[int, int]:
        return (max(-1000, min(1000, _lround(left * self.wheel_factors[0]))),
                max(-1000, min(1000, _lround(right * self.wheel_factors[1]))))


def _numbers(at: str, v, n: int, lo: float, hi: float, integer: bool) -> list:
    if not isinstance(v, (list, tuple)) or len(v) != n or not all(
            isinstance(x, int if integer else (int, float)) and not isinstance(x, bool) for x in v):
        raise ValueError(f"{at} must be {n} {'integers' if integer else 'numbers'}, got {v!r}"[:160])
    if not all(math.isfinite(x) and lo <= x <= hi for x in v):
        raise ValueError(f"{at} must lie in {lo:g}..{hi:g}, got {v!r}"[:160])
    return list(v)


def robot_ir(robot, index: int) -> RobotIr:
    """The RobotIr of world robot `robot` (robots[index]); ValueError naming an agent key the
    batch does not model or a bad value."""
    s = RobotIr(gains=tuple(robot.ir_gains), offsets=tuple(int(o) for o in robot.ir_offsets))
    for section, table in (robot.agent or {}).items():
        for key, v in table.items():
            at = f"robots[{index}].agent.{section}.{key}"
            if (section, key) not in AGENT_KEYS:
                raise ValueError(f"{at}: the batch simulator does not model this agent-host setting "
                                 f"(it models {', '.join(f'{a}.{b}' for a, b in AGENT_KEYS)})")
            if key == "calibrate":
                if not isinstance(v, bool):
                    raise ValueError(f"{at} must be true or false, got {v!r}")
                s.calibrate = v
            elif key == "offsets":
                s.host_offsets = _numbers(at, v, 8, 0, 4095, True)
            elif key == "samples":
                if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 256:
                    raise ValueError(f"{at} must be an integer 1..256, got {v!r}")
                s.samples = v
            elif key == "factors":
                s.wheel_factors = tuple(_numbers(at, v, 2, 0.5, 2.0, False))
            else:
                s.thresholds = _numbers(at, v, 8, 0, 4096, True)
    return s
