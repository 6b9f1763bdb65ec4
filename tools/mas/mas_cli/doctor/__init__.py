"""`epuck-mas doctor`: checks a robot (or every robot of a lab file) before a mission and prints
one line per check with pass / warn / fail / skip and what was measured: firmware identity,
link round trip and throughput, camera frame rate and mounting, IR readings, the mocap body,
and the clock offset to the state server. The measured link can be saved as a HIL profile.

Times are mission time (wall x MAS_TIME_SCALE, so a time-scaled HIL reads as the lab would)."""
from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass

from mas_protocol.clock import MissionClock

from .profile import link_profile, write_profile
from .remote import check_clock, check_mocap
from .results import CHECKS, ORIENTATIONS, WALL_SENSORS, Limits, Result
from .robot import LinkError, LinkFigures, RobotLink, check_camera, check_firmware, check_ir, \
    check_round_trip, check_throughput


@dataclass
class Target:
    rid: str
    device: str
    body: str
    robot_id: int
    expect_orientation: int | None = None


def check_robot(t: Target, args, lim: Limits, clock: MissionClock, session, mocap: tuple | None,
                offset_s: float | None = None) -> list[Result]:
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
                                   args.mocap_seconds, lim, clock, offset_s))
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
    from .. import components as C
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

            from .. import secure
            zconf = secure.config_for(zconf, secure.TOOL)     # a folder made by `epuck-mas certs`: the tool's
            session = zsession.open_client(endpoint or zsession.DEFAULT_ENDPOINT, zconf)
        except Exception as e:            # zenoh raises its own error types
            results.append(Result("-", "bus", "fail", f"cannot connect to {endpoint or zconf}: {e}", ""))
    try:
        # The clock first: bus pose ages are then taken on the state server's clock.
        clock_result = None
        if "clock" in args.checks:
            if session is None:
                clock_result = Result("-", "clock", "skip", "not done", "give --connect ENDPOINT (the state "
                                      "server's bus) to measure the clock offset")
            else:
                clock_result = check_clock(session, args.prefix, lim, clock)
        offset = clock_result.data.get("offset_ms") if clock_result else None
        for t in targets:
            mt = None
            if mocap:
                mt = (_source_for(mocap[0], t.body), mocap[1])
            results += check_robot(t, args, lim, clock, session, mt, None if offset is None else offset / 1e3)
        if clock_result:
            results.append(clock_result)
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
    d.add_argument("--zenoh-config", metavar="FILE|DIR", help="Zenoh JSON5 config instead of --connect (a folder made "
                   "by `epuck-mas certs`: its epuck-mas.json5)")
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
