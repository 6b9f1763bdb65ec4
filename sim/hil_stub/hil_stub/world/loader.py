"""Reads and validates world files (TOML or JSON) into world.model.World.

Every key is checked against the model: an unknown key, a wrong type or a value out of range
raises WorldError naming the key path (e.g. "boxes[2].colr"). Angles are degrees in files.
"""
from __future__ import annotations

import dataclasses
import json
import math
import tomllib
import typing
from pathlib import Path

from . import model as m
from .geometry import layout_problems

# Fields given in degrees in files, radians in the model.
_DEGREES = {(m.Box, "rotation"), (m.IrModel, "aperture"), (m.CameraModel, "hfov"),
            (m.Mocap, "heading_noise")}
_LISTS = {"walls": m.Wall, "boxes": m.Box, "cylinders": m.Cylinder, "robots": m.Robot}


class WorldError(ValueError):
    """A world file or world dictionary that cannot be used; the message names the key."""


def _number(path: str, v, kind=float):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise WorldError(f"{path}: expected a number, got {v!r}")
    if kind is int:
        if isinstance(v, float) and not v.is_integer():
            raise WorldError(f"{path}: expected an integer, got {v!r}")
        return int(v)
    if not math.isfinite(v):
        raise WorldError(f"{path}: must be finite, got {v!r}")
    return float(v)


def _convert(path: str, tp, v):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        inner = [a for a in args if a is not type(None)][0]
        return None if v is None else _convert(path, inner, v)
    if dataclasses.is_dataclass(tp):
        return _build(path, tp, v)
    if tp is dict:        # a free-form table checked by its consumer (robots[].agent)
        if not isinstance(v, dict) or not all(isinstance(x, dict) for x in v.values()):
            raise WorldError(f"{path}: expected a table of [section] tables, got {v!r}")
        return v
    if origin is tuple:
        if not isinstance(v, (list, tuple)) or len(v) != len(args):
            raise WorldError(f"{path}: expected a list of {len(args)} numbers, got {v!r}")
        return tuple(_number(f"{path}[{i}]", x, a) for i, (x, a) in enumerate(zip(v, args)))
    if tp is bool:
        if not isinstance(v, bool):
            raise WorldError(f"{path}: expected true or false, got {v!r}")
        return v
    if tp is str:
        if not isinstance(v, str):
            raise WorldError(f"{path}: expected a string, got {v!r}")
        return v
    if tp in (int, float):
        return _number(path, v, tp)
    raise WorldError(f"{path}: unsupported type {tp}")  # pragma: no cover


def _build(path: str, cls, data):
    if not isinstance(data, dict):
        raise WorldError(f"{path or 'world'}: expected a table, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            where = f"{path}.{key}" if path else key
            raise WorldError(f"unknown key '{where}'")
    kwargs = {}
    for f in dataclasses.fields(cls):
        where = f"{path}.{f.name}" if path else f.name
        if f.name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise WorldError(f"{where}: missing required key")
            continue
        raw = data[f.name]
        if cls is m.World and f.name in _LISTS:
            if not isinstance(raw, list):
                raise WorldError(f"{where}: expected a list of tables")
            kwargs[f.name] = [_build(f"{where}[{i}]", _LISTS[f.name], x) for i, x in enumerate(raw)]
            continue
        val = _convert(where, hints[f.name], raw)
        if (cls, f.name) in _DEGREES:
            val = math.radians(val)
        if cls is m.Robot and f.name == "start":
            val = (val[0], val[1], math.radians(val[2]))
        kwargs[f.name] = val
    return cls(**kwargs)


def _check_ranges(w: m.World) -> None:
    def need(cond, msg):
        if not cond:
            raise WorldError(msg)
    need(w.arena.width > 0 and w.arena.length > 0, "arena.width/length: must be > 0")
    need(w.arena.checker >= 0, "arena.checker: must be >= 0")
    for name, obj in (("arena", w.arena),) + tuple((f"walls[{i}]", x) for i, x in enumerate(w.walls)) \
            + tuple((f"boxes[{i}]", x) for i, x in enumerate(w.boxes)) \
            + tuple((f"cylinders[{i}]", x) for i, x in enumerate(w.cylinders)) \
            + tuple((f"robots[{i}]", x) for i, x in enumerate(w.robots)):
        for cf in ("colour", "wall_colour", "floor_colour", "checker_colour", "background"):
            if hasattr(obj, cf):
                need(all(0 <= c <= 255 for c in getattr(obj, cf)), f"{name}.{cf}: components 0..255")
    for i, b in enumerate(w.boxes):
        need(b.size[0] > 0 and b.size[1] > 0 and b.height > 0, f"boxes[{i}].size/height: must be > 0")
    for i, c in enumerate(w.cylinders):
        need(c.diameter > 0 and c.height > 0, f"cylinders[{i}].diameter/height: must be > 0")
    ids, names = set(), set()
    for i, r in enumerate(w.robots):
        need(1 <= r.id <= 65534, f"robots[{i}].id: must be 1..65534")
        need(r.id not in ids, f"robots[{i}].id: duplicate id {r.id}")
        need(r.name and r.name not in names, f"robots[{i}].name: empty or duplicate {r.name!r}")
        need(0 <= r.selector <= 15, f"robots[{i}].selector: must be 0..15")
        need(0 <= r.camera_orientation <= 3, f"robots[{i}].camera_orientation: 0 upright, 1 +90, 2 -90, 3 upside down")
        need(all(0 <= o <= 4095 for o in r.ir_offsets), f"robots[{i}].ir_offsets: ADC counts 0..4095")
        need(all(0 <= g <= 4 for g in r.ir_gains), f"robots[{i}].ir_gains: factors 0..4")
        ids.add(r.id)
        names.add(r.name)
    for label, f in [("faults", w.faults)] + [(f"robots[{i}].faults", r.faults) for i, r in enumerate(w.robots)]:
        if f is None:
            continue
        need(0 <= f.corrupt_rate <= 1 and 0 <= f.drop_rate <= 1, f"{label}: rates must be 0..1")
        need(f.latency_ms >= 0, f"{label}.latency_ms: must be >= 0")
        need(f.direction in ("tx", "rx", "both"), f"{label}.direction: one of tx, rx, both")
    need(w.ir.rays >= 1 and w.ir.rate_hz > 0 and w.ir.fade_to > 7.0, "ir: rays >= 1, rate_hz > 0, fade_to > 7")
    need(0 < w.camera.hfov < math.pi and w.camera.height > 0, "camera: 0 < hfov < 180 deg, height > 0")
    need(w.mocap.rate_hz > 0 and w.mocap.latency_ms >= 0 and w.mocap.dropout_rate >= 0, "mocap: rate_hz > 0, latency/dropout >= 0")
    lo, hi = w.mocap.dropout_duration
    need(0 < lo <= hi, "mocap.dropout_duration: 0 < min <= max")
    need(w.link.baud > 0 and w.link.bits_per_byte >= 8, "link: baud > 0, bits_per_byte >= 8")
    need(w.link.boot_window >= 0 and w.link.byte_timeout > 0, "link: boot_window >= 0, byte_timeout > 0")
    need(0 < w.physics.dt <= 0.01, "physics.dt: must be in (0, 0.01] s")
    from ..robot.profiles import ProfileError, load_profile
    for label, spec in [("link.profile", w.link.profile)] + [
            (f"robots[{i}].link_profile", r.link_profile) for i, r in enumerate(w.robots) if r.link_profile]:
        try:
            load_profile(spec)
        except ProfileError as e:
            raise WorldError(f"{label}: {e}") from None
    probs = layout_problems(w)
    need(not probs, "invalid layout: " + "; ".join(probs))


def world_from_dict(data: dict) -> m.World:
    w = _build("", m.World, data)
    _check_ranges(w)
    return w


def load_world(path: str | Path) -> m.World:
    """Load a .toml or .json world file; raise WorldError with the file name on any problem."""
    p = Path(path)
    try:
        text = p.read_bytes()
        data = json.loads(text) if p.suffix.lower() == ".json" else tomllib.loads(text.decode())
    except (OSError, ValueError) as e:   # tomllib.TOMLDecodeError and JSONDecodeError are ValueErrors
        raise WorldError(f"{p}: cannot read world file: {e}") from None
    # Profile files named in the world are relative to the world file.
    for holder in [data.get("link")] + list(data.get("robots") or []):
        if isinstance(holder, dict):
            for key in ("profile", "link_profile"):
                v = holder.get(key)
                if isinstance(v, str) and v.endswith(".toml") and not Path(v).is_absolute():
                    holder[key] = str(p.parent / v)
    try:
        return world_from_dict(data)
    except WorldError as e:
        raise WorldError(f"{p}: {e}") from None


def default_world_path() -> Path:
    return Path(__file__).resolve().parents[2] / "worlds" / "thesis_arena.toml"


def default_world() -> m.World:
    return load_world(default_world_path())
