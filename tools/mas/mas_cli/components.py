"""Command lines of the system's components, as the mission launcher starts them, and the lab
file. One function per component so the launcher reads like the architecture diagram."""
from __future__ import annotations

import os
import re
import socket
import sys

from . import robot_settings, secure
from .supervisor import Component

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def agent_binary() -> str:
    build = os.environ.get("MAS_BUILD", os.path.join(REPO, "build"))
    return os.path.join(build, "host", "agent_host", "app", "agent_host")


def _log(run_dir: str, name: str) -> str:
    return os.path.join(run_dir, "logs", f"{name}.log")


def sim_world(args):
    """The world the HIL stub will load for `epuck-mas sim` (--world, --random-world or the default)."""
    from hil_stub.world.generator import random_world
    from hil_stub.world.loader import default_world, load_world
    if args.world:
        return load_world(args.world)
    if getattr(args, "random_world", False):
        return random_world(args.seed, robots=args.robots)
    return default_world()


def world_arena(args) -> tuple[float, float]:
    """Arena width and length (cm) of the world the HIL stub will load."""
    w = sim_world(args)
    return w.arena.width, w.arena.length


def state_server(args, run_dir: str, endpoint: str, robots: list[int], env: dict[str, str],
                 zenoh_config: str | None = None, arena: tuple[float, float] | None = None) -> Component:
    argv = [sys.executable, "-u", "-m", "state_server", "--run-dir", run_dir,
            "--robots", ",".join(map(str, robots)), "--prefix", args.prefix,
            "--completion", str(args.completion), "--time-limit", str(args.time_limit),
            "--exit-on-complete"]
    argv += ["--zenoh-config", zenoh_config] if zenoh_config else ["--listen", endpoint]
    if arena:
        cfg = os.path.join(run_dir, "state_server.toml")
        with open(cfg, "w", encoding="utf-8") as f:
            f.write(f"[arena]\nwidth_cm = {arena[0]!r}\nlength_cm = {arena[1]!r}\n")
        argv += ["--config", cfg]
    return Component("state_server", argv, _log(run_dir, "state_server"), env, ready=r"state_server ready")


def hil_stub(args, run_dir: str, env: dict[str, str]) -> Component:
    argv = [sys.executable, "-u", "-m", "hil_stub", "--robots", str(args.robots),
            "--time-scale", str(args.time_scale), "--seed", str(args.seed),
            "--run-dir", os.path.join(run_dir, "hil"), "--vrpn-port", "0"]
    if args.world:
        argv += ["--world", args.world]
    elif getattr(args, "random_world", False):
        argv += ["--random-world", str(args.seed)]
    if getattr(args, "link_profile", None):
        argv += ["--link-profile", args.link_profile]
    return Component("hil_stub", argv, _log(run_dir, "hil_stub"), env, ready=r"hil_stub ready")


_PTY = re.compile(r"^robot (\d+) (\S+) (\S+) (\S+)$")       # robot <id> <name> <pty> <stable link>
_VRPN = re.compile(r"^vrpn ([\d.]+):(\d+)$")


def parse_hil_ready(lines: list[str]) -> tuple[dict[int, tuple[str, str]], tuple[str, int]]:
    """Robot rigid-body names and stable pty paths ({id: (name, path)}) and the VRPN endpoint
    from the HIL stub's start-up lines."""
    ptys: dict[int, tuple[str, str]] = {}
    vrpn = None
    for line in lines:
        m = _VRPN.search(line)
        if m:
            vrpn = (m.group(1), int(m.group(2)))
            continue
        m = _PTY.search(line)
        if m:
            ptys[int(m.group(1))] = (m.group(2), m.group(4))
    if vrpn is None:
        raise KeyError("the HIL stub printed no VRPN endpoint")
    return ptys, vrpn


def hil_control_path(lines: list[str]) -> str | None:
    for line in lines:
        if line.startswith("control "):
            return line.split(" ", 1)[1].strip()
    return None


def hil_status(path: str, timeout: float = 1.0) -> dict | None:
    """The HIL stub's status over its control socket (sim time, lag behind the mission clock)."""
    from hil_stub.control import send_command
    try:
        return send_command(path, "status", timeout)
    except (OSError, ValueError):
        return None


def _bus(endpoint: str, zenoh_config: str | None) -> list[str]:
    """A client's bus arguments: its Zenoh config file when there is one (its endpoints, TLS and
    identity are in it: an extra --connect would add a second, plain endpoint), else the endpoint."""
    return ["--zenoh-config", zenoh_config] if zenoh_config else ["--connect", endpoint]


def tracking_bridge(args, run_dir: str, endpoint: str, vrpn: tuple[str, int], bodies: dict[int, str],
                    env: dict[str, str], arena: tuple[float, float], zenoh_config: str | None = None) -> Component:
    host, port = vrpn
    argv = [sys.executable, "-u", "-m", "tracking_bridge", *_bus(endpoint, zenoh_config), "--bus-prefix", args.prefix,
            "--preset", "sim", "--arena", f"{arena[0]:g}x{arena[1]:g}"]
    for rid, name in bodies.items():
        argv += ["--source", f"vrpn://{name}@{host}:{port}", "--body", f"{name}={rid}"]
    return Component("tracking_bridge", argv, _log(run_dir, "tracking_bridge"), env, ready=r"tracking_bridge ready")


def tracking_bridge_lab(args, run_dir: str, endpoint: str, lab: dict, env: dict[str, str],
                        zenoh_config: str | None = None) -> Component:
    mocap = lab["mocap"]
    argv = [sys.executable, "-u", "-m", "tracking_bridge", *_bus(endpoint, zenoh_config), "--bus-prefix", args.prefix,
            "--preset", mocap.get("preset", "motive-yup")]
    if "origin_cm" in mocap:
        argv += ["--offset", ",".join(str(float(v)) for v in mocap["origin_cm"])]
    if "rotation_deg" in mocap:
        argv += ["--rotation-deg", str(float(mocap["rotation_deg"]))]
    sources = mocap["source"] if isinstance(mocap["source"], list) else [mocap["source"]]
    for s in sources:
        argv += ["--source", s]
    for r in lab["robots"]:
        argv += ["--body", f"{r.get('body', 'epuck%d' % r['id'])}={r['id']}"]
    return Component("tracking_bridge", argv, _log(run_dir, "tracking_bridge"), env, ready=r"tracking_bridge ready")


def prox_gap_ms(args) -> int | None:
    """The agent's bound on proximity age while images stream (mission ms). At high time scales
    the host's own scheduling latency (a few wall ms) is multiplied by the scale, so strips no
    longer fit a 90 ms bound and the camera would switch itself off: relax it, and say so."""
    if getattr(args, "prox_gap_ms", None):
        return args.prox_gap_ms
    scale = getattr(args, "time_scale", 1.0)
    return None if scale <= 2 else int(min(250, 90 + 15 * scale))   # x4: 150 ms, x10: 240 ms


# An agent host is up once ready, or once it waits for a robot device that is not there (a
# restart while the robot's pty is hung up): it stays up, the robot absent, until the device comes.
AGENT_READY = r"agent_host .*(ready|waiting for its device)"


def agent_host(args, run_dir: str, endpoint: str, robot_id: int, device: str, env: dict[str, str],
               zenoh_config: str | None = None) -> Component:
    argv = [agent_binary(), "--robot-id", str(robot_id), "--device", device, *_bus(endpoint, zenoh_config),
            "--prefix", args.prefix]
    if args.agent_config:
        argv += ["--config", args.agent_config]
    if getattr(args, "controller", None):
        argv += ["--controller", args.controller]
    if args.cell_charge is not None:
        argv += ["--cell-charge", str(args.cell_charge)]
    if args.agent_charge is not None:
        argv += ["--agent-charge", str(args.agent_charge)]
    if args.exponent is not None:
        argv += ["--exponent", str(args.exponent)]
    if args.no_camera:
        argv += ["--no-camera"]
    gap = prox_gap_ms(args)
    if gap:
        argv += ["--link.max_prox_gap_ms", str(gap)]
    return Component(f"agent_host_{robot_id}", argv, _log(run_dir, f"agent_host_{robot_id}"), env,
                     ready=AGENT_READY)


_LAB_KEYS = {"mocap": {"source", "preset", "origin_cm", "rotation_deg"},
             "zenoh": {"endpoint", "config"},
             "robots": robot_settings.ROBOT_KEYS}


def load_lab_file(path: str) -> dict:
    """Load and validate a lab TOML file; unknown keys are errors naming the key."""
    import tomllib
    with open(path, "rb") as f:
        try:
            lab = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"not valid TOML: {e}") from None
    for k in lab:
        if k not in _LAB_KEYS:
            raise ValueError(f"unknown section or key '{k}' (known: {', '.join(sorted(_LAB_KEYS))})")
    for sec in ("mocap", "zenoh"):
        if sec in lab and not isinstance(lab[sec], dict):
            raise ValueError(f"'{sec}' must be a table ([{sec}]), got {_kind(lab[sec])}")
    if "mocap" not in lab or "source" not in lab["mocap"]:
        raise ValueError("missing [mocap] source")
    if "robots" in lab and not (isinstance(lab["robots"], list) and all(isinstance(r, dict) for r in lab["robots"])):
        raise ValueError(f"'robots' must be [[robots]] tables (id, device, body), got {_kind(lab['robots'])}")
    if not lab.get("robots"):
        raise ValueError("no [[robots]] entries")
    lab.setdefault("zenoh", {})
    for sec in ("mocap", "zenoh"):
        for k in lab[sec]:
            if k not in _LAB_KEYS[sec]:
                raise ValueError(f"unknown key '{sec}.{k}'")
    _check_mocap(lab["mocap"])
    _check_zenoh(lab["zenoh"])
    ids = set()
    for i, r in enumerate(lab["robots"]):
        for k in r:
            if k not in _LAB_KEYS["robots"]:
                raise ValueError(f"unknown key 'robots[{i}].{k}'")
        if not isinstance(r.get("id"), int) or isinstance(r["id"], bool) or not 0 <= r["id"] < 0xFFFF:
            raise ValueError(f"robots[{i}].id must be an integer 0..65534")
        if not isinstance(r.get("device"), str) or not r["device"]:
            raise ValueError(f"robots[{i}].device must be a path")
        if "body" in r and (not isinstance(r["body"], str) or not r["body"] or "=" in r["body"]):
            raise ValueError(f"robots[{i}].body must be a rigid-body name (no '='), got {r['body']!r}")
        robot_settings.check_lab_robot(i, r, os.path.dirname(os.path.abspath(path)))
        if r["id"] in ids:
            raise ValueError(f"robot id {r['id']} appears twice")
        ids.add(r["id"])
    if "config" in lab["zenoh"]:
        secure.check_configs(lab["zenoh"]["config"], sorted(ids))     # each component's, when a folder
    return lab


def _kind(v) -> str:
    return f"{type(v).__name__} {v!r}"[:80]


def _number(v) -> bool:
    import math
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_mocap(m: dict) -> None:
    """Every [mocap] value is checked here, before anything starts (the tracking bridge would
    otherwise fail after the state server is already up)."""
    from tracking_bridge.transform import PRESETS
    src = m["source"]
    sources = src if isinstance(src, list) else [src]
    if not sources or not all(isinstance(s, str) and s for s in sources):
        raise ValueError(f"mocap.source must be a URL or a list of URLs, got {_kind(src)}")
    if "preset" in m and m["preset"] not in PRESETS:
        raise ValueError(f"mocap.preset must be one of {', '.join(PRESETS)}, got {m['preset']!r}")
    if "origin_cm" in m:
        o = m["origin_cm"]
        if not (isinstance(o, list) and len(o) == 2 and all(_number(v) for v in o)):
            raise ValueError(f"mocap.origin_cm must be two numbers [x, z] in cm, got {_kind(o)}")
    if "rotation_deg" in m and not _number(m["rotation_deg"]):
        raise ValueError(f"mocap.rotation_deg must be a number of degrees, got {_kind(m['rotation_deg'])}")


def _check_zenoh(z: dict) -> None:
    if "endpoint" in z and (not isinstance(z["endpoint"], str) or "/" not in z["endpoint"]):
        raise ValueError(f"zenoh.endpoint must be a Zenoh locator such as tcp/127.0.0.1:7447, "
                         f"got {_kind(z['endpoint'])}")
    if "config" in z:
        path = z["config"]
        if not isinstance(path, str) or not path:
            raise ValueError(f"zenoh.config must be a path to a Zenoh JSON5 file or a folder made by "
                             f"`epuck-mas certs`, got {_kind(path)}")
        if "endpoint" in z:
            raise ValueError("zenoh.endpoint and zenoh.config: give one (the config's endpoints are used)")
        if os.path.isdir(path):
            return                  # a folder of per-component configs: checked with the robots' ids
        if not os.path.isfile(path):
            raise ValueError(f"zenoh.config: file not found: {path}")
        import zenoh
        try:
            zenoh.Config.from_file(path)
        except Exception as e:       # zenoh raises its own error type for a bad file
            raise ValueError(f"zenoh.config: {path} is not a valid Zenoh config: {e}") from None


def check_lab(lab: dict) -> list[str]:
    """Everything that must be there before a lab mission starts: each robot's serial link answers
    `V`, the agent host is built, and the mocap source is reachable."""
    problems = []
    if not os.access(agent_binary(), os.X_OK):
        problems.append(f"agent host not built: {agent_binary()} (run scripts/setup)")
    for r in lab["robots"]:
        dev = r["device"]
        if not os.path.exists(dev):
            problems.append(f"robot {r['id']}: serial device {dev} does not exist")
            continue
        err = probe_robot(dev)
        if err:
            problems.append(f"robot {r['id']}: {dev}: {err}")
    sources = lab["mocap"]["source"] if isinstance(lab["mocap"]["source"], list) else [lab["mocap"]["source"]]
    for s in sources:
        err = probe_mocap(s)
        if err:
            problems.append(f"mocap {s}: {err}")
    return problems


def probe_robot(device: str, timeout: float = 3.0) -> str | None:
    """None when the robot answers `V` with a `v,` line."""
    import time

    import serial
    try:
        with serial.serial_for_url(device, baudrate=115200, timeout=0.1) as port:
            port.write(b"\x00\r")          # leave binary mode, end any partial line
            time.sleep(0.2)
            port.reset_input_buffer()
            port.write(b"V\r")
            deadline = time.monotonic() + timeout
            buf = b""
            while time.monotonic() < deadline:
                buf += port.read(64)
                if b"v," in buf and b"\n" in buf.split(b"v,", 1)[1]:
                    return None
            return "no answer to V (is the robot on, paired, and running sercom-compatible firmware?)"
    except (serial.SerialException, OSError) as e:
        return f"cannot open: {e}"


def probe_mocap(url: str, timeout: float = 2.0) -> str | None:
    """None when the mocap server accepts a connection (VRPN: TCP; NatNet is UDP: not probed)."""
    m = re.match(r"vrpn://[^@]+@([^:/]+)(?::(\d+))?", url)
    if not m:
        return None if url.startswith(("natnet://", "replay://")) else "unsupported source URL"
    try:
        with socket.create_connection((m.group(1), int(m.group(2) or 3883)), timeout=timeout):
            return None
    except OSError as e:
        return f"VRPN server not reachable: {e}"
