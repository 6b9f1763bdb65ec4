"""State-server configuration: typed sections loaded from TOML, validated, unknown keys rejected.

Defaults reproduce the thesis (Young 2011, Appendix B): 120 x 240 cells of 1 cm, footprint
+-6 cells at -0.01 per step, hit +0.1 while p <= 0.9, camera 13 x 13, fill every 10 steps,
completion at 75 % explored.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A configuration file or value is wrong; the message names the key."""


@dataclass
class ArenaConfig:
    width_cm: float = 120.0   # arena extent along x, cm (> 0)
    length_cm: float = 240.0  # arena extent along z, cm (> 0)
    cell_cm: float = 1.0      # square cell edge, cm (> 0)

    @property
    def rows(self) -> int:
        return int(round(self.width_cm / self.cell_cm))

    @property
    def cols(self) -> int:
        return int(round(self.length_cm / self.cell_cm))


@dataclass
class UpdateConfig:
    model: str = "increment"        # "increment" (thesis code) or "bayes" (eq. 3-1, log-odds)
    footprint_half: int = 6         # footprint square half-size, cells (13 x 13 for 6)
    footprint_delta: float = 0.01   # increment model: loss per step in the footprint, >= 0
    hit_delta: float = 0.1          # increment model: gain per proximity/camera hit
    hit_ceiling: float = 0.9        # increment model: a hit applies only while p <= this
    camera_half: int = 6            # camera target marks (2h+1)^2 cells around the centre
    free_delta: float = 0.01        # increment model: loss for an explicit free-space claim
    count_visits_from_hits: bool = True  # a hit cell counts as sampled (visit +1)


@dataclass
class SensorModel:
    """Per-sensor likelihoods for the Bayes model: detect = P(report occupied | occupied),
    false_pos = P(report occupied | free); both in (0, 1), detect != false_pos."""
    detect: float = 0.7
    false_pos: float = 0.1


@dataclass
class BayesConfig:
    proximity: SensorModel = field(default_factory=lambda: SensorModel(0.7, 0.1))
    camera: SensorModel = field(default_factory=lambda: SensorModel(0.6, 0.2))
    # The footprint says "free": its likelihood ratio is (1-detect)/(1-false_pos) per step.
    footprint: SensorModel = field(default_factory=lambda: SensorModel(0.1, 0.05))
    free: SensorModel = field(default_factory=lambda: SensorModel(0.1, 0.05))
    p_min: float = 0.02   # clamping limits keep the map responsive to new evidence
    p_max: float = 0.98


@dataclass
class FillConfig:
    enabled: bool = True
    every_steps: int = 10         # run object fill when step % every_steps == 0
    threshold: float = 0.49       # unknown-or-occupied: p > threshold
    min_area: int = 125           # blobs with fewer cells are dropped (bwareaopen)
    max_area: int = 800           # blobs with this many cells or more are unexplored space
    hit_threshold: float = 0.7    # a cell with p > this is a proximity hit
    fill_value: float = 1.0       # bayes model clamps this to p_max
    min_solidity: float = 0.0     # 0 = thesis; e.g. 0.6 also rejects concave (breached) blobs


@dataclass
class CoverageConfig:
    free_below: float = 0.4       # explored when p < free_below ...
    occupied_above: float = 0.6   # ... or p > occupied_above
    completion: float = 0.75      # run completes when explored cells > completion * cells
    visit_fraction: float = 0.75  # coverage count n: this fraction sampled at least n times


@dataclass
class ServerConfig:
    step_hz: float = 10.0          # server update steps per mission second (thesis control step)
    map_rate_hz: float = 10.0      # map publications per mission second
    map_visits: bool = True        # publish the visit plane with the map
    pose_timeout_s: float = 1.0    # a pose older than this (mission s) gets no footprint update
    start_on: str = "first_pose"   # "first_pose" or "ready": when the mission clock starts
    time_limit_s: float = 0.0      # abort after this mission time; 0 = no limit
    heartbeat_hz: float = 1.0
    reject_log_interval_s: float = 10.0
    # Physically impossible input is rejected (state_server/plausibility.py says why these).
    check_plausibility: bool = True
    max_speed_cm_s: float = 13.0       # e-puck top speed, cm per mission second
    camera_range_cm: float = 120.0     # farthest camera target (or free claim) from the robot
    proximity_range_cm: float = 12.0   # farthest proximity hit from the robot's centre
    pose_slack_cm: float = 10.0        # mocap noise, cell rounding, pose age
    # An entry stamped after the robot's newest accepted pose is judged as if at most this long
    # after it (mission s): the agents stop their robots within safety.max_pose_age_s plus a
    # control period (0.4 s by default) of their pose going stale. Keep it above that.
    stale_drive_s: float = 1.0
    # Another agent-host epoch takes over a robot's observations after its current one was
    # silent this long, mission s (protocol/bus.md "Epochs and sequence numbers").
    epoch_takeover_s: float = 1.0


@dataclass
class RecordsConfig:
    snapshot_every_steps: int = 100  # compressed map snapshot period
    report_every_steps: int = 100    # Figure-21 metrics screen period (thesis: 100)
    report_final: bool = True        # draw report/final*.png when the server stops
    checkpoint_every_steps: int = 100
    fsync: str = "interval"          # journal: "always", "interval" or "never"
    fsync_interval_s: float = 1.0
    mcap: bool = True
    mcap_grid_hz: float = 1.0        # foxglove.Grid copies of the map in the MCAP file
    mcap_map_hz: float = 2.0         # raw map payloads recorded (the map is ~90 % of the bytes)
    mcap_max_payload_bytes: int = 65536  # longer payloads are not recorded (counted)
    queue_jobs: int = 20000          # writes waiting for the disk; beyond, dropped and counted
    queue_mb: float = 64.0           # bytes waiting for the disk, MB


@dataclass
class Config:
    arena: ArenaConfig = field(default_factory=ArenaConfig)
    update: UpdateConfig = field(default_factory=UpdateConfig)
    bayes: BayesConfig = field(default_factory=BayesConfig)
    fill: FillConfig = field(default_factory=FillConfig)
    coverage: CoverageConfig = field(default_factory=CoverageConfig)
    server: ServerConfig = field(default_factory=ServerConfig)
    records: RecordsConfig = field(default_factory=RecordsConfig)

    def validate(self) -> "Config":
        _validate(self)
        return self

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _build(cls: type, data: Any, path: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{path or 'config'}: expected a table, got {type(data).__name__}")
    obj = cls()
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k, v in data.items():
        key = f"{path}.{k}" if path else k
        if k not in fields:
            raise ConfigError(f"unknown configuration key '{key}'")
        current = getattr(obj, k)
        if dataclasses.is_dataclass(current):
            setattr(obj, k, _build(type(current), v, key))
            continue
        setattr(obj, k, _coerce(current, v, key))
    return obj


def _coerce(current: Any, v: Any, key: str) -> Any:
    if isinstance(current, bool):
        if not isinstance(v, bool):
            raise ConfigError(f"'{key}' must be true or false, got {v!r}")
        return v
    if isinstance(current, int):
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(f"'{key}' must be an integer, got {v!r}")
        return v
    if isinstance(current, float):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"'{key}' must be a finite number, got {v!r}")
        return float(v)
    if isinstance(current, str):
        if not isinstance(v, str):
            raise ConfigError(f"'{key}' must be a string, got {v!r}")
        return v
    raise ConfigError(f"'{key}': unsupported value {v!r}")


def _check(cond: bool, key: str, msg: str) -> None:
    if not cond:
        raise ConfigError(f"'{key}' {msg}")


def _validate(c: Config) -> None:
    a = c.arena
    for k in ("width_cm", "length_cm", "cell_cm"):
        _check(getattr(a, k) > 0, f"arena.{k}", "must be > 0")
    _check(1 <= a.rows <= 2048 and 1 <= a.cols <= 2048, "arena",
           f"gives {a.rows} x {a.cols} cells; each side must be 1..2048")
    u = c.update
    _check(u.model in ("increment", "bayes"), "update.model", "must be 'increment' or 'bayes'")
    _check(0 <= u.footprint_half <= 64, "update.footprint_half", "must be 0..64")
    _check(0 <= u.camera_half <= 64, "update.camera_half", "must be 0..64")
    for k in ("footprint_delta", "hit_delta", "free_delta"):
        _check(0 <= getattr(u, k) <= 1, f"update.{k}", "must be in [0, 1]")
    _check(0 <= u.hit_ceiling <= 1, "update.hit_ceiling", "must be in [0, 1]")
    b = c.bayes
    for name in ("proximity", "camera", "footprint", "free"):
        s: SensorModel = getattr(b, name)
        _check(0 < s.detect < 1, f"bayes.{name}.detect", "must be in (0, 1)")
        _check(0 < s.false_pos < 1, f"bayes.{name}.false_pos", "must be in (0, 1)")
        _check(s.detect != s.false_pos, f"bayes.{name}", "detect must differ from false_pos")
    _check(0 < b.p_min < 0.5 < b.p_max < 1, "bayes.p_min", "and p_max must satisfy 0 < p_min < 0.5 < p_max < 1")
    f = c.fill
    _check(f.every_steps >= 1, "fill.every_steps", "must be >= 1")
    _check(0 < f.threshold < 1, "fill.threshold", "must be in (0, 1)")
    _check(f.min_area >= 1 and f.max_area > f.min_area, "fill.max_area", "must exceed fill.min_area >= 1")
    _check(0 < f.hit_threshold < 1, "fill.hit_threshold", "must be in (0, 1)")
    _check(0 <= f.fill_value <= 1, "fill.fill_value", "must be in [0, 1]")
    _check(0 <= f.min_solidity <= 1, "fill.min_solidity", "must be in [0, 1]")
    v = c.coverage
    _check(0 <= v.free_below <= 0.5 <= v.occupied_above <= 1, "coverage.free_below",
           "and occupied_above must satisfy 0 <= free_below <= 0.5 <= occupied_above <= 1")
    _check(0 < v.completion <= 1, "coverage.completion", "must be in (0, 1]")
    _check(0 < v.visit_fraction <= 1, "coverage.visit_fraction", "must be in (0, 1]")
    s = c.server
    for k in ("step_hz", "map_rate_hz", "heartbeat_hz", "pose_timeout_s", "reject_log_interval_s",
              "max_speed_cm_s", "camera_range_cm", "proximity_range_cm", "stale_drive_s"):
        _check(getattr(s, k) > 0, f"server.{k}", "must be > 0")
    _check(s.pose_slack_cm >= 0, "server.pose_slack_cm", "must be >= 0")
    _check(s.epoch_takeover_s >= 0, "server.epoch_takeover_s", "must be >= 0")
    _check(s.time_limit_s >= 0, "server.time_limit_s", "must be >= 0 (0 = no limit)")
    _check(s.start_on in ("first_pose", "ready"), "server.start_on", "must be 'first_pose' or 'ready'")
    r = c.records
    for k in ("snapshot_every_steps", "report_every_steps", "checkpoint_every_steps"):
        _check(getattr(r, k) >= 0, f"records.{k}", "must be >= 0 (0 = off)")
    _check(r.fsync in ("always", "interval", "never"), "records.fsync",
           "must be 'always', 'interval' or 'never'")
    for k in ("fsync_interval_s", "mcap_grid_hz", "mcap_map_hz", "queue_mb"):
        _check(getattr(r, k) > 0, f"records.{k}", "must be > 0")
    _check(r.mcap_max_payload_bytes >= 1024, "records.mcap_max_payload_bytes", "must be >= 1024")
    _check(r.queue_jobs >= 100, "records.queue_jobs", "must be >= 100")


def from_dict(data: dict[str, Any]) -> Config:
    return _build(Config, data, "").validate()


def load(path: str | Path | None) -> Config:
    """Load a TOML file (None = thesis defaults). Raises ConfigError naming the bad key."""
    if path is None:
        return Config().validate()
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"configuration file not found: {p}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{p}: not valid TOML: {e}") from None
    return from_dict(data)


def dumps(cfg: Config) -> str:
    import tomli_w
    return tomli_w.dumps(cfg.to_dict())
