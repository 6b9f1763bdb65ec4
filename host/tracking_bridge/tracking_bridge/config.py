"""Bridge configuration: a TOML file and command-line flags (flags win), validated, unknown
keys rejected by name. See README.md for the file layout."""
from __future__ import annotations

import argparse
import math
import tomllib
from dataclasses import dataclass, field

from .identity import BodyMap, parse_body_flag
from .transform import PRESETS, FrameTransform, preset

FRAME_KEYS = {"preset", "arena_cm", "up_axis", "flip", "rotation_deg", "offset_cm", "scale",
              "forward_axis"}
SCHEMA = {"sources": list, "prefix": str, "record": str, "log_level": str,
          "zenoh": {"connect": str, "config": str},
          "frame": {k: object for k in FRAME_KEYS},
          "bodies": dict,
          "status": {"stale_after_s": float, "rate_min_hz": float, "rate_max_hz": float,
                     "publish_hz": float}}


class ConfigError(ValueError):
    pass


@dataclass
class BridgeConfig:
    sources: list[str] = field(default_factory=list)
    bodies: dict[str, int] = field(default_factory=dict)
    prefix: str = "mas"
    connect: str | None = None          # Zenoh endpoint; None = the default rendezvous
    zenoh_config: str | None = None     # Zenoh JSON5 file instead of an endpoint
    frame: dict = field(default_factory=dict)
    stale_after_s: float = 0.5          # no valid pose for this long: stale
    rate_min_hz: float | None = None    # warn below (None: unchecked)
    rate_max_hz: float | None = None    # warn above
    publish_hz: float = 2.0             # tracking status rate
    record: str | None = None           # CSV of every raw sample, replayable
    log_level: str = "info"

    def transform(self) -> FrameTransform:
        f = dict(self.frame)
        try:
            arena = tuple(float(v) for v in f.pop("arena_cm", (120.0, 240.0)))
            if len(arena) != 2 or not all(v > 0 for v in arena):
                raise ValueError(f"arena_cm must be [width, length] > 0, got {arena}")
            base = preset(f.pop("preset", "motive-yup"), arena)
            base.update(f)
            if "offset_cm" in base:
                base["offset_cm"] = tuple(float(v) for v in base["offset_cm"])
            return FrameTransform(**base)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"frame: {e}") from None

    def body_map(self) -> BodyMap:
        try:
            return BodyMap(self.bodies)
        except ValueError as e:
            raise ConfigError(str(e)) from None

    def validate(self) -> "BridgeConfig":
        if not self.sources:
            raise ConfigError("no tracking source: give --source URL or `sources = [...]`")
        if not self.bodies:
            raise ConfigError("no body mapped to a robot: give --body NAME=ROBOT_ID or a [bodies] table")
        if not self.prefix.strip("/"):
            raise ConfigError("empty bus prefix")
        for name, v in (("stale_after_s", self.stale_after_s), ("publish_hz", self.publish_hz)):
            if not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"{name} must be a positive number, got {v}")
        lo, hi = self.rate_min_hz, self.rate_max_hz
        if lo is not None and hi is not None and lo > hi:
            raise ConfigError(f"rate band [{lo}, {hi}] Hz is empty")
        if self.log_level.lower() not in ("debug", "info", "warning", "error"):
            raise ConfigError(f"log_level {self.log_level!r}: one of debug, info, warning, error")
        self.transform()
        self.body_map()
        return self


def _check_table(table: dict, schema: dict, where: str) -> None:
    for key, value in table.items():
        path = f"{where}{key}"
        if key not in schema:
            raise ConfigError(f"unknown key {path!r} (known: {', '.join(sorted(schema))})")
        want = schema[key]
        if isinstance(want, dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{path!r} must be a table")
            _check_table(value, want, path + ".")
        elif want is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{path!r} must be a number, got {value!r}")
        elif want is not object and not isinstance(value, want):
            raise ConfigError(f"{path!r} must be a {want.__name__}, got {value!r}")


def load_file(path: str, cfg: BridgeConfig | None = None) -> BridgeConfig:
    cfg = cfg or BridgeConfig()
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise ConfigError(f"cannot read config {path}: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from None
    try:
        _check_table(doc, SCHEMA, "")
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    if "sources" in doc:
        if not all(isinstance(s, str) for s in doc["sources"]):
            raise ConfigError(f"{path}: 'sources' must be a list of URL strings")
        cfg.sources = list(doc["sources"])
    cfg.prefix = doc.get("prefix", cfg.prefix)
    cfg.record = doc.get("record", cfg.record)
    cfg.log_level = doc.get("log_level", cfg.log_level)
    z = doc.get("zenoh", {})
    cfg.connect = z.get("connect", cfg.connect)
    cfg.zenoh_config = z.get("config", cfg.zenoh_config)
    cfg.frame.update(doc.get("frame", {}))
    for name, robot in doc.get("bodies", {}).items():
        if isinstance(robot, bool) or not isinstance(robot, int):
            raise ConfigError(f"{path}: bodies.{name!r} must be an integer robot id, got {robot!r}")
        cfg.bodies[name] = robot
    st = doc.get("status", {})
    cfg.stale_after_s = float(st.get("stale_after_s", cfg.stale_after_s))
    cfg.rate_min_hz = st.get("rate_min_hz", cfg.rate_min_hz)
    cfg.rate_max_hz = st.get("rate_max_hz", cfg.rate_max_hz)
    cfg.publish_hz = float(st.get("publish_hz", cfg.publish_hz))
    return cfg


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m tracking_bridge",
                                description="Motion capture (VRPN, NatNet, replay) onto the bus.")
    p.add_argument("--config", help="TOML configuration file (flags override it)")
    p.add_argument("--source", action="append", metavar="URL",
                   help="vrpn://NAME@host[:port], natnet://host, replay://file.csv (repeatable)")
    p.add_argument("--body", action="append", metavar="NAME=ROBOT_ID",
                   help="map a rigid body (name, or id:N for a NatNet id) to a robot (repeatable)")
    p.add_argument("--connect", metavar="ENDPOINT", help="Zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config instead of --connect")
    p.add_argument("--bus-prefix", dest="prefix")
    p.add_argument("--preset", choices=PRESETS)
    p.add_argument("--arena", metavar="WxL", help="arena size in cm, e.g. 120x240")
    p.add_argument("--up-axis", choices=("y", "z"))
    p.add_argument("--flip", action=argparse.BooleanOptionalAction, default=None,
                   help="mirror the floor's second axis (left-handed set-ups)")
    p.add_argument("--rotation-deg", type=float)
    p.add_argument("--offset", metavar="X,Z", help="arena position (cm) of the mocap origin")
    p.add_argument("--scale", type=float, help="arena cm per mocap unit (100 for metres)")
    p.add_argument("--forward-axis", help="body axis the robot faces along: +x, -x, +y, ...")
    p.add_argument("--stale-after", type=float, metavar="S")
    p.add_argument("--rate-band", metavar="MIN:MAX", help="warn when a body's rate leaves it (Hz)")
    p.add_argument("--status-hz", type=float)
    p.add_argument("--record", metavar="FILE", help="write every raw sample to a replayable CSV")
    p.add_argument("--log-level")
    return p


def _pair(text: str, sep: str, what: str) -> tuple[float, float]:
    try:
        a, b = text.split(sep)
        return float(a), float(b)
    except ValueError:
        raise ConfigError(f"{what} wants two numbers separated by {sep!r}, got {text!r}") from None


def from_args(argv: list[str] | None = None) -> BridgeConfig:
    a = parser().parse_args(argv)
    cfg = load_file(a.config) if a.config else BridgeConfig()
    if a.source:
        cfg.sources = list(a.source)
    for text in a.body or []:
        try:
            name, robot = parse_body_flag(text)
        except ValueError as e:
            raise ConfigError(str(e)) from None
        cfg.bodies[name] = robot
    for attr in ("connect", "zenoh_config", "prefix", "record", "log_level"):
        if getattr(a, attr) is not None:
            setattr(cfg, attr, getattr(a, attr))
    if a.preset:
        cfg.frame["preset"] = a.preset
    if a.arena:
        cfg.frame["arena_cm"] = _pair(a.arena.lower(), "x", "--arena")
    if a.offset:
        cfg.frame["offset_cm"] = _pair(a.offset, ",", "--offset")
    for flag, key in (("up_axis", "up_axis"), ("flip", "flip"), ("rotation_deg", "rotation_deg"),
                      ("scale", "scale"), ("forward_axis", "forward_axis")):
        if getattr(a, flag) is not None:
            cfg.frame[key] = getattr(a, flag)
    if a.stale_after is not None:
        cfg.stale_after_s = a.stale_after
    if a.rate_band:
        cfg.rate_min_hz, cfg.rate_max_hz = _pair(a.rate_band, ":", "--rate-band")
    if a.status_hz is not None:
        cfg.publish_hz = a.status_hz
    return cfg.validate()
