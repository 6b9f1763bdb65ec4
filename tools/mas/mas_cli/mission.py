"""`epuck-mas sim` and `epuck-mas lab`: run a mission with every component as its own process
(state server, HIL stub or real robots, tracking bridge, one agent host per robot), show live
progress, stop cleanly, and leave a complete run folder with its report."""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time

from . import components as C
from . import timescale
from . import robot_settings
from . import runfolder
from . import secure
from .supervisor import Component, ComponentError, LinkWatch, Restarter, Supervisor, term_as_interrupt


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--completion", type=float, default=0.75,
                   help="explored fraction that completes the run (thesis: 0.75, 0.80, 0.85, 0.90)")
    p.add_argument("--time-limit", type=float, default=1800.0,
                   help="abort after this many mission seconds (default 1800)")
    p.add_argument("--run-dir", default=None, help="run folder (default runs/<date-time>)")
    p.add_argument("--prefix", default="mas", help="Zenoh key prefix (default mas)")
    p.add_argument("--zenoh-config", metavar="FILE|DIR", default=None,
                   help="Zenoh JSON5 config of every component (and of this tool's own session): one file they "
                   "all share, or a folder made by `epuck-mas certs` with one per component (mutual TLS and "
                   "access control, docs/secure-bus.md); lab: replaces the lab file's [zenoh] config")
    p.add_argument("--agent-config", default=None, help="agent host TOML file applied to every robot; each robot's own settings (lab file "
                   "[[robots]] keys, world robots[].agent) go over it for that robot only")
    p.add_argument("--controller", default=None, choices=("default", "thesis"),
                   help="named controller configuration of every agent host: default (escapes when stuck) or "
                        "thesis (Appendix C as printed); the --agent-config file's other keys modify it")
    p.add_argument("--cell-charge", type=float, default=None, help="maximum cell charge q_max (thesis sweep 0.01..10)")
    p.add_argument("--agent-charge", type=float, default=None, help="agent charge Q (thesis: 100)")
    p.add_argument("--exponent", type=float, default=None, help="distance exponent of the potential field (default 2)")
    p.add_argument("--no-camera", action="store_true", help="agents do not use their cameras")
    p.add_argument("--prox-gap-ms", type=int, default=None,
                   help="bound on proximity age while images stream, mission ms (agent default 90, kept up "
                   "to x2; faster sims use 90 + 15 x scale, at most 250, because host latency scales with "
                   "the time scale)")
    p.add_argument("--view", action="store_true",
                   help="live view in Foxglove: map, robots, trails, detections and status on ws://localhost:PORT "
                   "(layout: tools/mas/view/epuck-mas-layout.json)")
    p.add_argument("--view-port", type=int, default=8765, help="WebSocket port of --view (default 8765; 0: any free)")
    p.add_argument("--quiet", action="store_true", help="no live progress line")


def add_sim_parser(sub) -> None:
    s = sub.add_parser("sim", help="run a complete simulated mission (HIL stub, all host processes)",
                       description="Run the full stack in simulation: the HIL stub world with N virtual "
                       "e-pucks running the real firmware behind ptys, the tracking bridge on the stub's "
                       "VRPN stream, the state server, and one agent host per robot, over real Zenoh.")
    s.add_argument("--robots", type=int, default=3, help="number of robots (1..6 on the thesis arena; default 3)")
    s.add_argument("--world", default=None, help="world file (default: the thesis arena)")
    s.add_argument("--random-world", action="store_true", help="generate a random valid layout from --seed")
    s.add_argument("--time-scale", default="auto",
                   help="simulated seconds per wall second, or 'auto' (default): the highest scale this machine "
                   "sustains with margin, measured at start-up (see mas_cli/timescale.py); the tool warns "
                   "when the world cannot keep up")
    s.add_argument("--seed", type=int, default=1, help="random seed of the world and sensor noise (default 1)")
    s.add_argument("--link-profile", metavar="NAME|FILE", default=None,
                   help="robot links in the HIL: bluetooth (default, the thesis's 0.4-0.5 s per colour image), "
                   "ideal (a bare 115200 wire) or a profile file measured on a robot")
    _common(s)
    s.set_defaults(func=run_sim)


def add_lab_parser(sub) -> None:
    s = sub.add_parser("lab", help="run a mission on real robots from a lab file",
                       description="Launch the host processes for real e-pucks: checks every robot's serial "
                       "link and the mocap stream first, then runs the mission like sim.")
    s.add_argument("lab_file", help="lab TOML file: robots (id, device, rigid body and each robot's own settings: IR "
                   "threshold and offsets, start-up calibration, wheel factors, camera mounting, agent keys), "
                   "mocap source URL, Zenoh config")
    s.add_argument("--allow-no-camera", action="store_true",
                   help="run on when a robot's agent host says its camera cannot run (without this, lab refuses "
                   "to start, or stops, a camera mission whose camera is off; --no-camera runs without cameras)")
    _common(s)
    s.set_defaults(func=run_lab)


_event_seq = iter(range(2**32))    # the tool's run events: one sender (the process's epoch)
_event_seq_lock = threading.Lock()


def _next_event_seq() -> int:
    """seq of the tool's next run event, 0, 1, 2, ... over all its sessions (they share the
    process's epoch): receivers drop a repeated (epoch, seq, event, robot), so a constant seq
    could hide a second abort or drop report (protocol/bus.md, Epochs and sequence numbers)."""
    with _event_seq_lock:
        return next(_event_seq)


class Progress:
    """Watches the bus: map coverage, run events, telemetry of each robot."""

    def __init__(self, endpoint: str, prefix: str, zenoh_config: str | None = None):
        from mas_protocol import bus, zsession
        self.bus = bus
        self.session = zsession.open_client(endpoint, zenoh_config)
        self.explored = 0.0
        self.map_step = 0
        self.event = None
        self.telemetry: dict[int, object] = {}
        self.completed = threading.Event()
        self._subs = [
            self.session.declare_subscriber(f"{prefix}/map", self._on_map),
            self.session.declare_subscriber(f"{prefix}/event", self._on_event),
            self.session.declare_subscriber(f"{prefix}/telemetry/*", self._on_tel),
        ]

    def _decode(self, sample, kind):
        try:
            return self.bus.decode(bytes(sample.payload.to_bytes()), expect=kind)
        except Exception:
            return None

    def _on_map(self, sample) -> None:
        m = self._decode(sample, "M")
        if m is not None:
            self.explored, self.map_step = m.explored_fraction, m.step

    def _on_event(self, sample) -> None:
        e = self._decode(sample, "E")
        # agents' escapes and camera-off events are not run events
        if e is not None and e.event not in (self.bus.EVENT_ESCAPE, self.bus.EVENT_CAMERA_OFF):
            self.event = e
            if e.event in (self.bus.EVENT_COMPLETE, self.bus.EVENT_ABORT):
                self.completed.set()

    def _on_tel(self, sample) -> None:
        t = self._decode(sample, "T")
        if t is not None:
            self.telemetry[t.robot_id] = t

    def publish_event(self, prefix: str, event: int, reason: str, robot_id: int = 0xFFFF, mission_time: float = 0.0):
        from mas_protocol.clock import MissionClock
        msg = self.bus.Event(robot_id, _next_event_seq(), MissionClock().now(), mission_time, self.explored,
                             event, reason)
        self.session.put(f"{prefix}/event", msg.encode())

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        self.session.close()


class Interrupt:
    """Ctrl-C and SIGTERM once every component is up: the handler only flags them (it takes no
    lock and raises nothing), and the mission loop stops the mission at its next look. Armed as
    the last step of a start-up, so no signal falls between start-up (where it raises
    KeyboardInterrupt) and the loop, such as while the loop opens its bus session."""

    def __init__(self):
        self._hits: list[int] = []
        self.old = signal.signal(signal.SIGINT, lambda *_: self._hits.append(1))
        signal.signal(signal.SIGTERM, lambda *_: self._hits.append(1))

    def __bool__(self) -> bool:
        return bool(self._hits)


def _run(args, sup: Supervisor, run_dir: str, robots: list[int], agents: dict[int, Component],
         endpoint: str, clock, interrupted: Interrupt, hil_control: str | None = None) -> int:
    """Common mission loop once every component is up."""
    max_lag = 0.0
    warned_lag = False
    next_lag_check = time.monotonic() + 2.0
    old = interrupted.old
    dropped: dict[int, str] = {}
    links = LinkWatch(robots, clock.now())
    # A dead state server comes back from its journal; a dead tracking bridge or agent host
    # comes back as a new incarnation (new epoch: nothing it sends is taken for a repeat).
    restarter = Restarter(sup, names=("state_server", "tracking_bridge", *(c.name for c in agents.values())))
    wall0 = time.monotonic()
    reason = "completed"
    prog = None
    try:
        # A bus that cannot be joined ends the mission like any other abort: the finally stops
        # what runs.
        try:
            prog = Progress(endpoint, args.prefix, secure.config_for(args.zenoh_config, secure.TOOL))
        except Exception as e:
            reason = f"aborted: the mission tool could not join the bus: {e}"
            print(f"epuck-mas: {reason}", file=sys.stderr)
        while prog is not None:
            if prog.completed.wait(0.5):
                reason = "completed" if prog.event.event == prog.bus.EVENT_COMPLETE else f"aborted: {prog.event.reason}"
                break
            if interrupted:
                reason = "interrupted (Ctrl-C)"
                prog.publish_event(args.prefix, prog.bus.EVENT_ABORT, "interrupted by the operator")
                break
            for rid, comp in list(agents.items()):
                if rid not in dropped and not comp.alive() and restarter.can_restart(comp):
                    new_comp = restarter.restart(comp, clock.now() - clock.origin)
                    # One that did not come up (e.g. its bus was restarting too) stands in its
                    # place and is tried again at the next look, up to the restart bound.
                    agents[rid] = new_comp or next(c for c in sup.components if c.name == comp.name)
                    _write_pids(run_dir, sup)
                    continue
                if rid not in dropped and not comp.alive():
                    dropped[rid] = f"agent host exited with status {comp.returncode()}"
                    print(f"\nrobot {rid} dropped out: {dropped[rid]} (log: {comp.log_path})")
                    prog.publish_event(args.prefix, prog.bus.EVENT_ROBOT_DROPPED, dropped[rid], robot_id=rid)
            lost, back = links.update(dict(prog.telemetry), clock.now())
            for rid, why in lost.items():
                if rid not in dropped:
                    dropped[rid] = why
                    print(f"\nrobot {rid} dropped out: {why}")
                    prog.publish_event(args.prefix, prog.bus.EVENT_ROBOT_DROPPED, why, robot_id=rid)
            for rid in back:
                if rid in dropped and agents[rid].alive():
                    dropped[rid] += f"; link back at mission {clock.now() - clock.origin:.0f} s"
                    print(f"\nrobot {rid}: link back at mission {clock.now() - clock.origin:.0f} s (it stays "
                          "dropped from this run)", flush=True)
            if all(not c.alive() for c in agents.values()):
                reason = "aborted: every agent host died"
                prog.publish_event(args.prefix, prog.bus.EVENT_ABORT, "every agent host died")
                break
            core = [c for c in sup.components if c.name in ("state_server", "hil_stub", "tracking_bridge")]
            dead = [c for c in core if not c.alive()]
            if dead:
                # The state server exits by itself right after publishing the complete event:
                # give that event a moment to arrive before calling it a failure.
                if dead[0].name == "state_server" and dead[0].returncode() == 0 and prog.completed.wait(3.0) \
                        and prog.event.event == prog.bus.EVENT_COMPLETE:
                    reason = "completed"
                    break
                if restarter.can_restart(dead[0]):
                    rc = dead[0].returncode()
                    if restarter.restart(dead[0], clock.now() - clock.origin) is not None:
                        _write_pids(run_dir, sup)
                        continue
                    if restarter.can_restart(next(c for c in sup.components if c.name == dead[0].name)):
                        continue        # tried again at the next look (a peer it needs may be restarting)
                    reason = f"aborted: {dead[0].name} exited with status {rc} and did not come up again"
                    break
                reason = f"aborted: {dead[0].name} exited with status {dead[0].returncode()}"
                if restarter.count(dead[0].name):
                    reason += f" (after {restarter.count(dead[0].name)} restarts)"
                break
            if hil_control and time.monotonic() >= next_lag_check:
                next_lag_check = time.monotonic() + 2.0
                st = C.hil_status(hil_control)
                if st:
                    max_lag = max(max_lag, float(st.get("lag", 0.0)))
                    if max_lag > 2.0 and not warned_lag:
                        warned_lag = True
                        print(f"\nwarning: the simulated world trails the mission clock by {max_lag:.1f} s: this "
                              f"machine cannot run x{args.time_scale:g}; robots move slower than they should "
                              f"in mission time. Lower --time-scale for faithful results.", flush=True)
            sim_t = (clock.now() - clock.origin)
            if sim_t > args.time_limit + 5:
                reason = "aborted: time limit"
                prog.publish_event(args.prefix, prog.bus.EVENT_ABORT, "time limit")
                break
            if not args.quiet:
                wall = time.monotonic() - wall0
                line = (f"\rcoverage {prog.explored * 100:5.1f} % of {args.completion * 100:.0f} %  "
                        f"mission {sim_t:7.1f} s  wall {wall:6.1f} s  robots {len(agents) - len(dropped)}/{len(agents)}")
                sys.stdout.write(line)
                sys.stdout.flush()
    finally:
        # Shutdown is not interruptible: a second Ctrl-C or a SIGTERM must not leave components.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if not args.quiet:
            print()
        mission_s = max(clock.now() - clock.origin, 1e-6)
        cpu = _component_cpu(sup)
        try:
            if prog is not None:
                prog.close()
        except Exception as e:
            print(f"warning: closing the progress session: {e}")
        order = list(agents.values()) + [c for c in reversed(sup.components) if c not in agents.values()]
        sup.stop_all(order)
        signal.signal(signal.SIGINT, old)
    wall = time.monotonic() - wall0
    usage = {"time_scale": getattr(args, "time_scale", 1.0),
             "cpu_per_mission_s": {k: round(v / mission_s, 4) for k, v in cpu.items()}}
    usage["cpu_per_mission_s"]["total"] = round(sum(cpu.values()) / mission_s, 4)
    usage["restarts"] = restarter.records()    # (merged into summary.json with the usage)
    return _summary(run_dir, reason, wall, dropped, robots, max_lag if hil_control else None, usage)


def _component_cpu(sup: Supervisor) -> dict[str, float]:
    """CPU seconds (user + system) each running component has used, from /proc."""
    out = {}
    tick = os.sysconf("SC_CLK_TCK")
    for c in sup.components:
        if not c.alive():
            continue
        try:
            with open(f"/proc/{c.proc.pid}/stat", encoding="ascii") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[c.name] = out.get(c.name, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def _summary(run_dir: str, reason: str, wall: float, dropped: dict[int, str], robots: list[int],
             max_lag: float | None = None, usage: dict | None = None) -> int:
    metrics, _ = runfolder.read_metrics(run_dir)
    summary = {"result": reason, "wall_time_s": round(wall, 2), "robots": robots,
               "dropped": {str(k): v for k, v in dropped.items()}}
    if max_lag is not None:
        summary["world_max_lag_s"] = round(max_lag, 3)
    if usage:
        summary.update(usage)
    try:
        path, why = runfolder.write_json(run_dir, "summary.json", {**summary, "metrics": metrics})
    except OSError as e:
        path, why = None, e.strerror or str(e)
    print(f"mission {reason}; wall time {wall:.1f} s; run folder {run_dir}")
    if why:
        print(f"  the run folder could not be written ({why}): "
              + (f"summary written to {path}" if path else "no summary written"))
    if metrics:
        ttc = metrics.get("time_to_complete_s")
        tot = metrics.get("total", {})
        print(f"  explored {metrics.get('explored_fraction', 0) * 100:.1f} % of the arena"
              + (f", time to complete {ttc:.1f} s (mission time)" if ttc else ""))
        print(f"  total distance {tot.get('distance_cm', 0):.0f} cm, proximity detections "
              f"{tot.get('prox_detections', 0)}, image detections {tot.get('image_detections', 0)}")
        for rid, r in sorted(metrics.get("robots", {}).items(), key=lambda kv: int(kv[0])):
            ratio = r.get("wheel_ratio_lr")
            print(f"  robot {rid}: distance {r.get('distance_cm', 0):.0f} cm, proximity detections "
                  f"{r.get('prox_detections', 0)}, camera frames {r.get('images', 0)}, image detections "
                  f"{r.get('image_detections', 0)}" + (f", left/right wheel ratio {ratio:.3f}" if ratio else ""))
    for rid, why in dropped.items():
        print(f"  robot {rid} dropped out: {why}")
    for rid in robots:
        why = _camera_off(run_dir, rid)
        if why:
            print(f"  robot {rid}: CAMERA OFF: {why}")
    return 0 if reason == "completed" else 1


def _camera_off(run_dir: str, rid: int) -> str | None:
    """The reason the agent host logged for running without its camera ("camera off: ..."),
    or None when it did not."""
    path = os.path.join(run_dir, "logs", f"agent_host_{rid}.log")
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                at = line.find("camera off: ")
                if at >= 0:
                    return line[at + len("camera off: "):].strip()
    except OSError:
        pass
    return None


def _write_pids(run_dir: str, sup: Supervisor) -> None:
    """Process ids of the components (for operators and fault-injection tests)."""
    pids = {c.name: c.proc.pid for c in sup.components if c.proc}
    try:
        runfolder.write_json(run_dir, "pids.json", pids)
    except OSError as e:
        print(f"warning: pids.json not written: {e.strerror or e}")


def _new_run_dir(args) -> str:
    """Create the run folder (RunFolderError when it cannot be written) and make Ctrl-C or
    SIGTERM during start-up stop what already runs."""
    run_dir = runfolder.create(args.run_dir)
    term_as_interrupt()
    return run_dir


def _start_failed(cmd: str, run_dir: str, sup: Supervisor, e: BaseException) -> int:
    """Stop what started, say why, and mark the run folder as a failed start."""
    msg = "interrupted during start-up" if isinstance(e, KeyboardInterrupt) else str(e)
    print(f"epuck-mas {cmd}: {msg}", file=sys.stderr)
    sup.stop_all()
    where = runfolder.mark_failed(run_dir, msg)
    if where:
        print(f"epuck-mas {cmd}: nothing is running; {where} marks this run folder as a failed start",
              file=sys.stderr)
    return 1


def run_sim(args) -> int:
    from mas_protocol.clock import MissionClock

    if not 1 <= args.robots <= 20:
        print("epuck-mas sim: --robots must be 1..20", file=sys.stderr)
        return 2
    try:
        fixed = timescale.parse(str(args.time_scale))
    except ValueError as e:
        print(f"epuck-mas sim: {e}", file=sys.stderr)
        return 2
    if fixed is None:
        choice = timescale.choose(args.robots, camera=not args.no_camera)
        args.time_scale = choice.scale
        print(f"time scale x{choice.scale:g} chosen at start-up ({choice.reason})", flush=True)
    else:
        args.time_scale = fixed
    zcfg = args.zenoh_config
    if zcfg:
        try:
            secure.check_configs(zcfg, list(range(1, args.robots + 1)), args.prefix)
        except ValueError as e:
            print(f"epuck-mas sim: {e}", file=sys.stderr)
            return 2
    try:                    # the world's per-robot agent settings, checked before anything starts
        robot_over = robot_settings.world_overrides(args)
    except (OSError, ValueError) as e:
        print(f"epuck-mas sim: {e}", file=sys.stderr)
        return 2
    bad = robot_settings.check_agent_settings(C.agent_binary(), {f"world robot {k} agent": v for k, v in robot_over.items()})
    if bad:
        print("\n".join(f"epuck-mas sim: {b}" for b in bad), file=sys.stderr)
        return 2
    try:
        run_dir = _new_run_dir(args)
    except runfolder.RunFolderError as e:
        print(f"epuck-mas sim: {e}", file=sys.stderr)
        return 2
    clock = MissionClock(scale=args.time_scale, origin=time.time())
    env = clock.env()
    robots = list(range(1, args.robots + 1))
    endpoint = f"tcp/127.0.0.1:{C.free_port()}"
    sup = Supervisor()
    agents: dict[int, Component] = {}
    try:
        arena = C.world_arena(args)
        sup.start(C.state_server(args, run_dir, endpoint, robots, env, arena=arena,
                                 zenoh_config=secure.config_for(zcfg, secure.SERVER)))
        if args.view:
            from .view import start as start_view
            start_view(sup, args, run_dir, endpoint, robots, env)
        sup.start(C.hil_stub(args, run_dir, env), ready_timeout=60)
        ptys, vrpn = C.parse_hil_ready(sup.components[-1].lines)
        hil_control = C.hil_control_path(sup.components[-1].lines)
        missing = [r for r in robots if r not in ptys]
        if missing:
            raise KeyError(f"the world has no robot with id {missing[0]}")
        sup.start(C.tracking_bridge(args, run_dir, endpoint, vrpn, {r: ptys[r][0] for r in robots}, env, arena,
                                    zenoh_config=secure.config_for(zcfg, secure.BRIDGE)))
        for rid in robots:
            comp = C.agent_host(args, run_dir, endpoint, rid, ptys[rid][1], env,
                                zenoh_config=secure.config_for(zcfg, secure.agent(rid)))
            robot_settings.apply(comp, run_dir, rid, args.agent_config, robot_over.get(rid, {}))
            sup.start(comp, ready_timeout=30)
            agents[rid] = comp
        interrupted = Interrupt()
    except (ComponentError, KeyError, OSError, ValueError, KeyboardInterrupt) as e:
        return _start_failed("sim", run_dir, sup, e)
    _write_pids(run_dir, sup)
    print(f"mission started: {len(robots)} robots, time scale x{args.time_scale:g}, run folder {run_dir}", flush=True)
    gap = C.prox_gap_ms(args)
    if gap and not args.prox_gap_ms:
        print(f"note: at x{args.time_scale:g} proximity may be up to {gap} ms old while images stream "
              f"(90 ms at x2 and below; --prox-gap-ms to change)", flush=True)
    return _run(args, sup, run_dir, robots, agents, endpoint, clock, interrupted, hil_control)


class CameraOff(ValueError):
    """A robot's camera cannot run in a camera mission (epuck-mas lab refuses to start)."""


class CameraGuard:
    """epuck-mas lab's rule for cameras: when an agent host says its camera cannot run (its
    `camera off: <why>` log line at start-up, or bus event 6 on its `<p>/event/agent/<id>` at any
    time), a camera mission does not start, or stops with an abort event naming the robot and
    the reason, unless the user passed --allow-no-camera. A mission without cameras
    (--no-camera, camera.enabled = false) has nothing to report. Subscribed before the agent hosts start, so no report is missed."""

    def __init__(self, args, endpoint: str, robots: list[int], zenoh_config: str | None):
        from mas_protocol import bus, zsession
        self.bus, self.prefix, self.allow = bus, args.prefix, args.allow_no_camera
        self.robots = set(robots)
        self.off: dict[int, str] = {}
        self.armed = False
        self.lock = threading.Lock()
        self.session = zsession.open_client(endpoint, zenoh_config)
        # The agents' own key, and the run key that agent hosts used before it.
        self.subs = [self.session.declare_subscriber(bus.key_event_agent(args.prefix, "*"), self._on_event),
                     self.session.declare_subscriber(bus.key_event(args.prefix), self._on_event)]

    def _on_event(self, sample) -> None:
        try:
            e = self.bus.decode(bytes(sample.payload.to_bytes()), expect="E")
        except Exception:
            return
        if e.event != self.bus.EVENT_CAMERA_OFF or e.robot_id not in self.robots:
            return
        key = str(sample.key_expr)
        if key != self.bus.key_event(self.prefix) and self.bus.agent_event_error(self.prefix, key, e):
            return      # robot N's camera is said on event/agent/N only
        with self.lock:
            if e.robot_id in self.off:
                return
            self.off[e.robot_id] = e.reason.removeprefix("camera off: ")
            armed = self.armed
        if armed:
            self._act(e.robot_id)

    def _act(self, rid: int) -> None:
        why = self.off[rid]
        if self.allow:
            print(f"\nepuck-mas lab: robot {rid}: camera off: {why}; running on without it (--allow-no-camera)",
                  flush=True)
            return
        print(f"\nepuck-mas lab: robot {rid}: camera off: {why}: stopping the camera mission "
              "(--allow-no-camera runs on without it)", file=sys.stderr, flush=True)
        reason = f"robot {rid} camera off: {why}"[:200] + " (--allow-no-camera runs on)"
        from mas_protocol.clock import MissionClock
        msg = self.bus.Event(0xFFFF, _next_event_seq(), MissionClock().now(), 0.0, 0.0, self.bus.EVENT_ABORT, reason)
        try:
            self.session.put(f"{self.prefix}/event", msg.encode())
        except Exception as ex:
            print(f"epuck-mas lab: the abort event was not sent: {ex}", file=sys.stderr)

    def check_started(self, run_dir: str, rid: int) -> None:
        """After robot rid's agent host is ready: CameraOff unless its camera runs or it may not."""
        why = _camera_off(run_dir, rid)
        with self.lock:
            if why and rid not in self.off:
                self.off[rid] = why
            why = self.off.get(rid)
        if why and not self.allow:
            raise CameraOff(f"robot {rid}: camera off: {why}. A camera mission does not start without its "
                            "cameras: pass --allow-no-camera to run without this robot's camera, or --no-camera "
                            "to run without cameras")
        if why:
            print(f"epuck-mas lab: robot {rid}: camera off: {why}; running on without it (--allow-no-camera)",
                  flush=True)

    def arm(self) -> None:
        """From now on a report stops the mission (or is said, with --allow-no-camera)."""
        with self.lock:
            self.armed = True

    def close(self) -> None:
        try:
            for sub in self.subs:
                sub.undeclare()
            self.session.close()
        except Exception:
            pass


def run_lab(args) -> int:
    from mas_protocol.clock import MissionClock

    try:
        lab = C.load_lab_file(args.lab_file)
        if args.zenoh_config or lab["zenoh"].get("config"):
            secure.check_configs(args.zenoh_config or lab["zenoh"]["config"], [r["id"] for r in lab["robots"]],
                                 args.prefix)
    except (OSError, ValueError) as e:
        print(f"epuck-mas lab: {args.lab_file}: {e}", file=sys.stderr)
        return 2
    args.zenoh_config = zcfg = args.zenoh_config or lab["zenoh"].get("config")
    problems = C.check_lab(lab)
    problems += robot_settings.check_agent_settings(
        C.agent_binary(), {f"robots[{i}]": robot_settings.overrides(r) for i, r in enumerate(lab["robots"])})
    if problems:
        for p in problems:
            print(f"epuck-mas lab: {p}", file=sys.stderr)
        print("epuck-mas lab: not starting: fix the problems above", file=sys.stderr)
        return 1
    try:
        run_dir = _new_run_dir(args)
    except runfolder.RunFolderError as e:
        print(f"epuck-mas lab: {e}", file=sys.stderr)
        return 2
    clock = MissionClock(scale=1.0, origin=time.time())
    env = clock.env()
    endpoint = lab["zenoh"].get("endpoint", f"tcp/127.0.0.1:{C.free_port()}")
    robots = [r["id"] for r in lab["robots"]]
    sup = Supervisor()
    agents: dict[int, Component] = {}
    guard = None
    try:
        sup.start(C.state_server(args, run_dir, endpoint, robots, env,
                                 zenoh_config=secure.config_for(zcfg, secure.SERVER)))
        if not args.no_camera:
            guard = CameraGuard(args, endpoint, robots, secure.config_for(zcfg, secure.TOOL))
        if args.view:
            from .view import start as start_view
            start_view(sup, args, run_dir, endpoint, robots, env)
        sup.start(C.tracking_bridge_lab(args, run_dir, endpoint, lab, env,
                                        zenoh_config=secure.config_for(zcfg, secure.BRIDGE)))
        for r in lab["robots"]:
            comp = C.agent_host(args, run_dir, endpoint, r["id"], r["device"], env,
                                zenoh_config=secure.config_for(zcfg, secure.agent(r["id"])))
            robot_settings.apply(comp, run_dir, r["id"], args.agent_config, robot_settings.overrides(r))
            sup.start(comp, ready_timeout=30)
            agents[r["id"]] = comp
            if guard:
                guard.check_started(run_dir, r["id"])
        interrupted = Interrupt()
    except (ComponentError, OSError, ValueError, KeyboardInterrupt) as e:
        if guard:
            guard.close()
        return _start_failed("lab", run_dir, sup, e)
    _write_pids(run_dir, sup)
    if guard:
        guard.arm()
        for rid in robots:          # reported between a robot's start and now
            if rid in guard.off and not guard.allow:
                guard._act(rid)
                break
    try:
        return _run(args, sup, run_dir, robots, agents, endpoint, clock, interrupted)
    finally:
        if guard:
            guard.close()
