"""Per-robot settings: a lab file's [[robots]] keys beyond id, device and body (the host's
calibration of that robot: IR offsets and threshold, start-up IR calibration, wheel factors,
camera mounting; its measured link profile; any agent-host setting under [robots.agent]) and a
world's robots[].agent tables. They become that robot's own agent configuration file, written
into the run folder over --agent-config, so one robot's settings reach its agent host only."""
from __future__ import annotations

import os
import subprocess
import tempfile

ROBOT_KEYS = {"id", "device", "body", "ir_offsets", "ir_threshold", "calibrate_ir", "wheel_factor",
              "camera_orientation", "link_profile", "agent"}

# Lab key -> the agent configuration key it sets.
_AGENT_KEY = {"ir_offsets": ("ir", "offsets"), "ir_threshold": ("avoidance", "thresholds"),
              "calibrate_ir": ("ir", "calibrate"), "wheel_factor": ("wheel", "factors"),
              "camera_orientation": ("camera", "orientation")}


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _num(v) -> bool:
    import math
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_lab_robot(i: int, r: dict, base_dir: str | None = None) -> None:
    """The per-robot keys of robots[i] (unknown keys are refused by the caller); ValueError
    naming the key. A link profile file is relative to `base_dir` (the lab file's folder)."""
    at = f"robots[{i}]"
    if "ir_offsets" in r:
        o = r["ir_offsets"]
        if not (isinstance(o, list) and len(o) == 8 and all(_int(v) and 0 <= v <= 4095 for v in o)):
            raise ValueError(f"{at}.ir_offsets must be 8 integers 0..4095 (ps0..ps7), got {o!r}"[:160])
    if "ir_threshold" in r:
        t = r["ir_threshold"]
        one = _int(t) and 0 <= t <= 4096
        eight = isinstance(t, list) and len(t) == 8 and all(_int(v) and 0 <= v <= 4096 for v in t)
        if not (one or eight):
            raise ValueError(f"{at}.ir_threshold must be an integer 0..4096 or 8 of them (ps0..ps7), got {t!r}"[:160])
    if "calibrate_ir" in r and not isinstance(r["calibrate_ir"], bool):
        raise ValueError(f"{at}.calibrate_ir must be true or false, got {r['calibrate_ir']!r}")
    if "wheel_factor" in r:
        w = r["wheel_factor"]
        if not (isinstance(w, list) and len(w) == 2 and all(_num(v) and 0.5 <= v <= 2.0 for v in w)):
            raise ValueError(f"{at}.wheel_factor must be [left, right], each 0.5..2, got {w!r}"[:160])
    if "camera_orientation" in r:
        c = r["camera_orientation"]
        if not (_int(c) and 0 <= c <= 3):
            raise ValueError(f"{at}.camera_orientation must be 0 upright, 1 turned +90, 2 turned -90 or "
                             f"3 upside down, got {c!r}")
    if "link_profile" in r:
        from hil_stub.robot.profiles import ProfileError, load_profile
        p = r["link_profile"]
        if not isinstance(p, str) or not p:
            raise ValueError(f"{at}.link_profile must be a profile name or file, got {p!r}")
        try:
            from pathlib import Path
            load_profile(p, Path(base_dir) if base_dir else None)
        except ProfileError as e:
            raise ValueError(f"{at}.link_profile: {e}") from None
    if "agent" in r:
        check_agent_table(f"{at}.agent", r["agent"])
    overrides(r, at)          # a key given twice


def check_agent_table(at: str, table) -> None:
    if not (isinstance(table, dict) and all(isinstance(v, dict) for v in table.values())):
        raise ValueError(f"{at} must be a table of [section] tables (e.g. [robots.agent.planner]), got {table!r}"[:160])


def overrides(r: dict, at: str = "robot") -> dict:
    """The agent configuration this robot's keys set: {section: {key: value}}."""
    out = {sec: dict(keys) for sec, keys in (r.get("agent") or {}).items()}
    for lab_key, (sec, key) in _AGENT_KEY.items():
        if lab_key not in r:
            continue
        if key in out.get(sec, {}):
            raise ValueError(f"{at}: {lab_key} and agent.{sec}.{key} set the same thing: give one")
        v = r[lab_key]
        out.setdefault(sec, {})[key] = [v] * 8 if lab_key == "ir_threshold" and _int(v) else v
    return out


def _load_base(base_config: str | None) -> dict:
    import tomllib
    if not base_config:
        return {}
    with open(base_config, "rb") as f:
        try:
            return tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"--agent-config {base_config}: not valid TOML: {e}") from None


def merged(base_config: str | None, over: dict) -> dict:
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in _load_base(base_config).items()}
    for sec, keys in over.items():
        if not isinstance(doc.get(sec), dict):
            doc[sec] = {}
        doc[sec].update(keys)
    return doc


def _write_toml(path: str, doc: dict) -> None:
    import tomli_w
    with open(path, "wb") as f:
        tomli_w.dump(doc, f)


def check_agent_settings(agent_binary: str, robots: dict[str, dict]) -> list[str]:
    """Each robot's agent settings ({label: overrides}) as its agent host reads them (unknown
    keys, types, ranges), before anything starts: `agent_host --print-config` on them alone."""
    problems = []
    if not os.access(agent_binary, os.X_OK):
        return problems            # check_lab says the agent host is not built
    for label, over in robots.items():
        if not over:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "robot.toml")
            try:
                _write_toml(path, over)
            except (TypeError, ValueError) as e:
                problems.append(f"{label}: {e}")
                continue
            r = subprocess.run([agent_binary, "--print-config", "--config", path], capture_output=True,
                               text=True, timeout=30)
            if r.returncode != 0:
                for line in r.stderr.splitlines():
                    line = line.removeprefix("agent_host: ")
                    if line.startswith(path):
                        line = line[len(path):].lstrip(":0123456789 ")
                    problems.append(f"{label}: {line}")
    return problems


def apply(comp, run_dir: str, robot_id: int, base_config: str | None, over: dict) -> None:
    """Point an agent host's command line at this robot's own settings (a file in the run folder
    that is --agent-config with the robot's keys over it) and at its calibration record."""
    argv = comp.argv
    if over:
        path = os.path.join(run_dir, f"agent_host_{robot_id}.toml")
        _write_toml(path, merged(base_config, over))
        if "--config" in argv:
            argv[argv.index("--config") + 1] = path
        else:
            argv += ["--config", path]
    argv += ["--ir.calibration_file", os.path.join(run_dir, f"agent-{robot_id}-calibration.json")]


def world_overrides(args) -> dict[int, dict]:
    """{robot id: agent settings} of the world `epuck-mas sim` runs (robots[].agent)."""
    from .components import sim_world          # components imports this module
    return {r.id: dict(r.agent) for r in sim_world(args).robots if r.agent}
