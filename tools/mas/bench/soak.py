"""Soak run (a benchmark that prints figures, not a test): full-stack missions (`epuck-mas sim
--time-scale auto`) back to back until their mission time adds up to --minutes (30 by default,
--quick: 3), with seeded random faults of every class injected throughout, and the figures of
issue 14:

- link: corruption and drops (1e-3 per byte for a few seconds), hang-ups, freezes (the HIL's
  control socket, sim/hil_stub/hil_stub/control.py);
- mocap: dropouts of a robot's body (control socket `dropout`);
- process: SIGKILL of an agent host, the tracking bridge or the state server (pids from the run
  folder's pids.json; the tool's supervisor restarts each, at most 3 times per mission, so the
  schedule kills each at most twice per mission);
- hostile peer: a Zenoh session on the mission's bus publishing forged observations (a fresh
  epoch, or the real agent's epoch with seq +1..+3, +999, +5000; camera targets and proximity
  hits far beyond the robot's reach), forged poses (impossible jumps, fresh epoch), forged maps
  (huge seq, explored 100 %), forged agent events (escape, camera off), random bytes on every
  key and 2 MB payloads. Forged run events (abort, complete) only with --forge-run-events: on
  the open bus of `sim` they end a mission by design (the secure bus refuses them,
  docs/secure-bus.md), so they would end the soak at once.

Why consecutive missions: a 3-robot mission on the thesis arena completes 80 % in about 4 to 6
mission minutes, and a completion target it cannot reach would make the outcome "time limit".
Each mission is a fresh run folder (runs/soak/<time>/mission-K), seed K, the thesis arena.

Figures, from records the stack keeps anyway plus a bus monitor of our own:
- outcome of each mission (summary.json);
- observations: real ones sent (every (robot, epoch, seq) the monitor saw that the hostile peer
  did not forge, plus seqs missing within an epoch's range: sent, seen by nobody), applied (the
  state server's journal, tailed while it runs: every accepted observation is in it), lost =
  sent and never applied (those sent after the mission ended are not counted); rejects by reason
  (metrics.json); real entries the plausibility bounds rejected (sent entries minus applied);
- forged ones applied: any forged observation entry (matched by its exact coordinates) in the
  journal, any forged pose in trajectories.csv;
- the longest drive without fresh data: pose, by each agent host's own mission clock (its status
  lines: the oldest pose it let the robot drive on, i.e. the age at which a stale pose stopped a
  driving robot; bound safety.max_pose_age_s = 0.3 s), and as the monitor saw it, from the
  agents' telemetry (wheel speeds not 0) against the newest valid real pose the monitor had (the
  monitor's own delays on a loaded machine count too, so this is an upper bound);
  proximity, from the HIL's status polled every 0.1 s wall: the robot's body moving while no byte
  reached its host (resolution one poll; the bound is link.max_prox_gap_ms, stopped at once by
  the agent, and the firmware's 500 ms command watchdog when the host is cut off);
- restarts and their recovery time (summary.json), agents' link counters (their logs).

    python tools/mas/bench/soak.py               # 30 mission minutes
    python tools/mas/bench/soak.py --quick       # about 3 mission minutes
Plot: docs/figures/soak.png (faults and explored fraction over mission time).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import signal
import struct
import subprocess
import sys
import threading
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
CLASSES = ("corrupt", "drop", "hangup", "freeze", "dropout", "kill_agent", "kill_bridge", "kill_server", "hostile")
ARENA = (120.0, 240.0)
MAX_POSE_AGE_S = 0.3
# The documented bound on a stale-pose drive (host/agent_host/README.md, "Pose age bound"): the
# pose age bound plus the lease command's transit to the robot (bluetooth profile: 15 +/- 8 ms
# one way) and the HIL's lag on the mission clock; 0.1 s for both. (Before the lease: the bound
# plus one control period, a step that ran late.)
POSE_DRIVE_BOUND_S = MAX_POSE_AGE_S + 0.1


def _mission_now(origin: float, scale: float) -> float:
    return (time.time() - origin) * scale


# ---- the schedule ---------------------------------------------------------------------------
@dataclass
class Fault:
    at: float                 # mission s after the mission's start
    kind: str
    robot: int = 0
    duration: float = 0.0
    done_at: float | None = None
    result: str = ""

    def label(self) -> str:
        who = f" robot {self.robot}" if self.robot else ""
        dur = f" {self.duration:.1f} s" if self.duration else ""
        return f"{self.kind}{who}{dur}"


def schedule(seed: int, robots: int, horizon: float, gap: float) -> list[Fault]:
    """Faults at Poisson times (mean gap mission s), every class in turn shuffled, each process
    killed at most twice (the supervisor restarts each at most 3 times per mission)."""
    rng = random.Random(seed)
    out, t, kills = [], 20.0, {}          # (start-up takes the first ~15 mission s)
    bag: list[str] = []
    while True:
        t += rng.expovariate(1.0 / gap)
        if t > horizon:
            return out
        if not bag:
            bag = list(CLASSES)
            rng.shuffle(bag)
        kind = bag.pop()
        r = rng.randint(1, robots)
        key = kind + (str(r) if kind == "kill_agent" else "")
        if kind.startswith("kill"):
            if kills.get(key, 0) >= 2:
                continue
            kills[key] = kills.get(key, 0) + 1
        dur = {"corrupt": rng.uniform(2, 8), "drop": rng.uniform(2, 8), "hangup": rng.uniform(0.5, 5),
               "freeze": rng.uniform(0.5, 3), "dropout": rng.uniform(0.5, 4)}.get(kind, 0.0)
        out.append(Fault(round(t, 1), kind, r if kind not in ("kill_bridge", "kill_server", "hostile") else 0,
                         round(dur, 1)))


# ---- the journal tail -----------------------------------------------------------------------
class JournalTail:
    """Every observation record the state server journals (its accepted ones), read while it
    runs: log-G.bin files are opened as they appear and kept open, so a checkpoint that unlinks
    one loses nothing."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.files: dict[str, list] = {}          # name -> [fd, offset, inode]
        self.applied: set[tuple[int, int, int]] = set()
        self.entries: set[tuple[float, float]] = set()
        self.applied_entries = 0

    def poll(self) -> None:
        from mas_protocol import bus
        try:
            names = sorted(p.name for p in self.folder.glob("log-*.bin"))
        except OSError:
            names = []
        for n in names:
            try:
                ino = os.stat(self.folder / n).st_ino
            except OSError:
                continue
            cur = self.files.get(n)
            if cur is None or cur[2] != ino:
                try:
                    self.files[n] = [os.open(self.folder / n, os.O_RDONLY), 0, ino]
                except OSError:
                    continue
        for n, f in list(self.files.items()):
            fd, off, _ = f
            size = os.fstat(fd).st_size
            if size < off:            # a torn tail cut at recovery: read again (sets dedupe)
                off = 0
            data = os.pread(fd, size - off, off) if size > off else b""
            pos = 0
            while pos + 8 <= len(data):
                length, crc = struct.unpack_from("<II", data, pos)
                end = pos + 8 + length
                if length < 1 or end > len(data):
                    break
                body = data[pos + 8:end]
                if zlib.crc32(body) != crc:
                    break
                pos = end
                if body[:1] == b"O":
                    try:
                        m = bus.decode(body[1:], "obs")
                    except Exception:
                        continue
                    if (m.robot_id, m.epoch, m.seq) not in self.applied:
                        self.applied.add((m.robot_id, m.epoch, m.seq))
                        self.applied_entries += len(m.entries)
                    for e in m.entries:
                        self.entries.add((e.x, e.z))
            f[1] = off + pos

    def close(self) -> None:
        for fd, _, _ in self.files.values():
            os.close(fd)
        self.files.clear()


# ---- the bus monitor and the hostile peer ---------------------------------------------------
def _f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0]


class Bus:
    """One Zenoh client session on the mission's bus: monitor (real observations, poses,
    telemetry, maps) and hostile peer (forged and junk payloads)."""

    def __init__(self, endpoint: str, origin: float, scale: float, prefix: str = "mas", seed: int = 0):
        from mas_protocol import bus, zsession
        self.bus, self.prefix, self.origin, self.scale = bus, prefix, origin, scale
        self.rng = random.Random(seed)
        self.session = zsession.open_client(endpoint, None)
        self.lock = threading.Lock()
        self.forged_crc: set[int] = set()
        self.forged_xz: set[tuple[float, float]] = set()
        self.forged_pose_xz: set[tuple[float, float]] = set()
        self.forged = {"obs": 0, "obs_entries": 0, "pose": 0, "map": 0, "event": 0, "junk": 0, "oversize": 0}
        self.sent: dict[tuple[int, int], dict[int, float]] = {}     # (robot, epoch) -> seq -> mission s seen
        self.sent_entries: dict[tuple[int, int, int], int] = {}
        self.pose: dict[int, tuple[float, float, float]] = {}        # robot -> (stamp, x, z) newest valid real
        self.pose_epoch: dict[int, int] = {}
        self.agent_epoch: dict[int, int] = {}
        self.agent_seq: dict[int, int] = {}
        self.stale: dict[int, tuple[float, float]] = {}              # robot -> (max pose age driving, at)
        self.explored: list[tuple[float, float]] = []
        self.ended_at: float | None = None
        k = lambda *p: "/".join([prefix, *p])
        self.subs = [self.session.declare_subscriber(k("obs", "*"), self._on_obs),
                     self.session.declare_subscriber(k("pose", "*"), self._on_pose),
                     self.session.declare_subscriber(k("telemetry", "*"), self._on_tel),
                     self.session.declare_subscriber(k("map"), self._on_map),
                     self.session.declare_subscriber(k("event"), self._on_event)]

    def now(self) -> float:
        return _mission_now(self.origin, self.scale)

    def _dec(self, sample, kind):
        try:
            raw = bytes(sample.payload.to_bytes())
            return raw, self.bus.decode(raw, expect=kind)
        except Exception:
            return None, None

    def _on_obs(self, sample) -> None:
        raw, m = self._dec(sample, "obs")
        if m is None:
            return
        with self.lock:
            if zlib.crc32(raw) in self.forged_crc or self.ended_at is not None:
                return
            self.sent.setdefault((m.robot_id, m.epoch), {})[m.seq] = self.now()
            self.sent_entries[(m.robot_id, m.epoch, m.seq)] = len(m.entries)
            self.agent_epoch[m.robot_id], self.agent_seq[m.robot_id] = m.epoch, m.seq

    def _on_pose(self, sample) -> None:
        raw, p = self._dec(sample, "pose")
        if p is None or not p.tracking_valid:
            return
        with self.lock:
            if zlib.crc32(raw) in self.forged_crc:
                return
            self.pose[p.robot_id] = (p.stamp, p.x, p.z)
            self.pose_epoch[p.robot_id] = p.epoch

    def _on_tel(self, sample) -> None:
        _, t = self._dec(sample, "telemetry")
        if t is None or (t.speed_left == 0 and t.speed_right == 0):
            return
        with self.lock:
            p = self.pose.get(t.robot_id)
            if p is None:
                return
            age = t.stamp - p[0]
            if age > self.stale.get(t.robot_id, (0.0, 0.0))[0]:
                self.stale[t.robot_id] = (age, t.stamp - self.origin)

    def _on_map(self, sample) -> None:
        raw, m = self._dec(sample, "map")
        if m is None:
            return
        with self.lock:
            if zlib.crc32(raw) not in self.forged_crc:
                self.explored.append((self.now(), m.explored_fraction))

    def _on_event(self, sample) -> None:
        raw, e = self._dec(sample, "event")
        if e is not None and e.event in (self.bus.EVENT_COMPLETE, self.bus.EVENT_ABORT):
            with self.lock:
                if zlib.crc32(raw) not in self.forged_crc and self.ended_at is None:
                    self.ended_at = self.now()

    # -- hostile peer --
    def _put(self, key: str, payload: bytes, what: str) -> None:
        with self.lock:
            self.forged_crc.add(zlib.crc32(payload))
            self.forged[what] += 1
        try:
            self.session.put("/".join([self.prefix, key]), payload)
        except Exception:
            pass

    def _far_point(self, rid: int) -> tuple[float, float] | None:
        """A point in the arena at least 170 cm from the robot's pose (beyond the camera's 120 cm
        reach plus what it can drive and the slack)."""
        p = self.pose.get(rid)
        if p is None:
            return None
        for _ in range(50):
            x, z = self.rng.uniform(3, ARENA[0] - 3), self.rng.uniform(3, ARENA[1] - 3)
            if math.hypot(x - p[1], z - p[2]) >= 170:
                return _f32(x), _f32(z)
        return None

    def hostile_burst(self, robots: list[int], forge_run_events: bool = False) -> str:
        bus, rng, stamp = self.bus, self.rng, self.origin + self.now()
        n0 = dict(self.forged)
        for rid in robots:
            with self.lock:
                ep, sq = self.agent_epoch.get(rid), self.agent_seq.get(rid, 0)
            variants = [(bus.new_epoch(), rng.randrange(0, 2 ** 32))]
            if ep is not None:
                variants += [(ep, sq + rng.randint(1, 3)), (ep, sq + 999), (ep, sq + 5000)]
            for epoch, seq in variants:
                pts = [self._far_point(rid) for _ in range(3)]
                pts = [p for p in pts if p is not None]
                if not pts:
                    continue
                entries = [bus.ObsEntry(bus.SENSOR_CAMERA, 0, *pts[0])] + \
                          [bus.ObsEntry(bus.SENSOR_PROX, rng.randint(0, 7), *q) for q in pts[1:]]
                with self.lock:
                    self.forged_xz.update(pts)
                    self.forged["obs_entries"] += len(entries)
                self._put(f"obs/{rid}", bus.Observation(rid, seq % 2 ** 32, stamp, entries, epoch).encode(), "obs")
            far = self._far_point(rid)
            if far is not None:
                with self.lock:
                    self.forged_pose_xz.add(far)
                self._put(f"pose/{rid}", bus.Pose(rid, rng.randrange(2 ** 31), stamp, stamp, far[0], far[1],
                                                   0.0, True, bus.new_epoch()).encode(), "pose")
        occ = bus.quantise(__import__("numpy").full((120, 240), 0.0))
        self._put("map", bus.MapMsg(2 ** 32 - 5, stamp, 120, 240, 1.0, 0.0, 0.0, 0, 1.0, 2 ** 31, occ,
                                    epoch=bus.new_epoch()).encode(), "map")
        for ev in (bus.EVENT_ESCAPE, bus.EVENT_CAMERA_OFF) + ((bus.EVENT_ABORT, bus.EVENT_COMPLETE)
                                                             if forge_run_events else ()):
            self._put("event", bus.Event(rng.choice(robots), rng.randrange(2 ** 32), stamp, self.now(), 1.0, ev,
                                         "forged by the soak's hostile peer", bus.new_epoch()).encode(), "event")
        for key in [f"obs/{robots[0]}", f"pose/{robots[-1]}", "map", "event", f"telemetry/{robots[0]}",
                    f"heartbeat/agent/{robots[0]}", "map/current"]:
            self._put(key, rng.randbytes(rng.randint(1, 400)), "junk")
        self._put(f"obs/{rng.choice(robots)}", rng.randbytes(2 * 1024 * 1024), "oversize")
        return ", ".join(f"{k} {self.forged[k] - n0[k]}" for k in self.forged if self.forged[k] != n0[k])

    def close(self) -> None:
        for s in self.subs:
            try:
                s.undeclare()
            except Exception:
                pass
        try:
            self.session.close()
        except Exception:
            pass


# ---- HIL status poll: bodies moving while no byte reaches their host ------------------------
class HilWatch:
    def __init__(self, control: str):
        self.control = control
        self.last: dict[int, tuple] = {}
        self.run_start: dict[int, float | None] = {}
        self.longest: dict[int, tuple[float, float]] = {}      # robot -> (sim s moving without host bytes, at)
        self.polls = 0

    def poll(self) -> None:
        from hil_stub.control import send_command
        try:
            st = send_command(self.control, "status", timeout=2.0)
        except (OSError, ValueError):
            return
        if not st.get("ok"):
            return
        self.polls += 1
        t = float(st["sim_time"])
        for r in st["robots"]:
            rid, cur = r["id"], (t, r["x"], r["z"], r["heading"], r["link"]["to_host"])
            prev = self.last.get(rid)
            self.last[rid] = cur
            if prev is None:
                continue
            moving = math.hypot(cur[1] - prev[1], cur[2] - prev[2]) > 0.03 or abs(cur[3] - prev[3]) > 0.003
            silent = cur[4] == prev[4]
            if moving and silent:
                start = self.run_start.get(rid) or prev[0]
                self.run_start[rid] = start
                if t - start > self.longest.get(rid, (0.0, 0.0))[0]:
                    self.longest[rid] = (t - start, start)
            else:
                self.run_start[rid] = None


# ---- one mission ----------------------------------------------------------------------------
def _control(path: str, line: str) -> str:
    from hil_stub.control import send_command
    try:
        r = send_command(path, line)
        return "ok" if r.get("ok") else f"refused: {r.get('error')}"
    except (OSError, ValueError) as e:
        return f"failed: {e}"


def _kill(run_dir: Path, name: str) -> str:
    try:
        pid = json.loads((run_dir / "pids.json").read_text())[name]
        os.kill(pid, signal.SIGKILL)
        return f"SIGKILL pid {pid}"
    except (OSError, KeyError, ValueError) as e:
        return f"failed: {e}"


def _wait_for(pred, timeout: float, proc) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.2)
    return False


def _agent_counters(run_dir: Path, rid: int) -> dict:
    """Link counters summed over the agent host's incarnations (last status line of each)."""
    keys = ("hangups", "reconnects", "garbage streams", "heals", "stale stops", "rejects")
    tot = {k: 0 for k in keys}
    last = None
    try:
        lines = (run_dir / "logs" / f"agent_host_{rid}.log").read_text(errors="replace").splitlines()
    except OSError:
        return tot
    p99 = oldest = 0.0
    for ln in lines + ["# start"]:
        if ln.startswith("#") and " start: " in ln or ln == "# start":
            if last:
                for k in keys:
                    m = re.search(rf"\b{k} (\d+)", last)
                    if m:
                        tot[k] += int(m.group(1))
            last = None
        elif " status t=" in ln:
            last = ln
            m = re.search(r"prox age ms median \S+ p99 (\S+)", ln)
            if m:
                p99 = max(p99, float(m.group(1)))
            m = re.search(r"oldest pose driven on ([0-9.]+)s", ln)
            if m:
                oldest = max(oldest, float(m.group(1)))
    tot["prox_age_p99_ms_max"] = p99
    tot["oldest_pose_driven_s_max"] = oldest
    return tot


def run_mission(k: int, args, out: Path, t_offset: float, timeline: list) -> dict:
    run_dir = out / f"mission-{k}"
    seed = args.seed + k
    horizon = args.time_limit
    faults = schedule(seed * 7919, args.robots, horizon, args.fault_gap)
    cmd = [sys.executable, "-m", "mas_cli", "sim", "--robots", str(args.robots), "--seed", str(seed),
           "--time-scale", args.time_scale, "--completion", str(args.completion),
           "--time-limit", str(args.time_limit), "--run-dir", str(run_dir), "--quiet"]
    print(f"\n== mission {k}: {' '.join(['epuck-mas'] + cmd[3:])}", flush=True)
    print(f"   planned faults (seed {seed * 7919}, first 12 of {len(faults)}): "
          + "; ".join(f"{f.at:.0f} s {f.label()}" for f in faults[:12]), flush=True)
    log = open(out / f"mission-{k}.out", "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    res = {"mission": k, "run_dir": str(run_dir), "faults": []}
    ok = _wait_for(lambda: (run_dir / "pids.json").exists(), 300, proc)
    if not ok:
        proc.wait()
        log.close()
        res["outcome"] = f"did not start (exit {proc.returncode}); see {out / f'mission-{k}.out'}"
        print("   " + res["outcome"])
        return res
    info = json.loads((run_dir / "run.json").read_text())
    origin, scale, endpoint = info["time_origin"], info["time_scale"], info["endpoint"]
    control = str(run_dir / "hil" / "control.sock")
    b = Bus(endpoint, origin, scale, seed=seed)
    jt = JournalTail(run_dir / "journal")
    hw = HilWatch(control)
    pending = list(faults)
    undo: list[tuple[float, str, Fault]] = []
    by_epoch: dict[int, dict] = {}        # the state server's metrics.json, newest of each incarnation
    next_metrics = 0.0
    t0 = 0.0                  # fault times, like summary.json's, are mission s since the clock's origin
    try:
        while proc.poll() is None:
            now = _mission_now(origin, scale)
            jt.poll()
            hw.poll()
            if time.monotonic() >= next_metrics:
                next_metrics = time.monotonic() + 2.0
                _read_metrics(run_dir, by_epoch)
            while pending and now - t0 >= pending[0].at:
                f = pending.pop(0)
                f.done_at = now
                r = f.robot
                if f.kind == "corrupt":
                    f.result = _control(control, f"fault {r} corrupt_rate=1e-3")
                    undo.append((now + f.duration, f"fault {r} corrupt_rate=0", f))
                elif f.kind == "drop":
                    f.result = _control(control, f"fault {r} drop_rate=1e-3")
                    undo.append((now + f.duration, f"fault {r} drop_rate=0", f))
                elif f.kind == "hangup":
                    f.result = _control(control, f"hangup {r} {f.duration}")
                elif f.kind == "freeze":
                    f.result = _control(control, f"freeze {r}")
                    undo.append((now + f.duration, f"thaw {r}", f))
                elif f.kind == "dropout":
                    f.result = _control(control, f"dropout {r} {f.duration}")
                elif f.kind == "kill_agent":
                    f.result = _kill(run_dir, f"agent_host_{r}")
                elif f.kind == "kill_bridge":
                    f.result = _kill(run_dir, "tracking_bridge")
                elif f.kind == "kill_server":
                    f.result = _kill(run_dir, "state_server")
                elif f.kind == "hostile":
                    f.result = b.hostile_burst(list(range(1, args.robots + 1)), args.forge_run_events)
                res["faults"].append(f)
                if not f.result.startswith("failed"):
                    timeline.append((t_offset + f.at, f.kind))
                print(f"   {now - t0:7.1f} s  {f.label():28s} {f.result}", flush=True)
            for u in [u for u in undo if now >= u[0]]:
                undo.remove(u)
                _control(control, u[1])
            time.sleep(0.1)
    except KeyboardInterrupt:
        try:
            os.killpg(proc.pid, signal.SIGTERM)  # the tool stops its components on it
        except ProcessLookupError:
            pass
        try:
            proc.wait(120)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        raise
    finally:
        log.close()
        jt.poll()
        b.close()
    time.sleep(0.5)
    jt.poll()
    jt.close()
    _read_metrics(run_dir, by_epoch)
    rejects: dict[str, int] = {}
    for m in by_epoch.values():        # each incarnation's counts are totals over the mission
        for k2, v in (m.get("rejects") or {}).items():
            rejects[k2] = max(rejects.get(k2, 0), v)
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {}
    metrics = summary.get("metrics") or {}
    res.update(outcome=summary.get("result", f"no summary.json (exit {proc.returncode})"),
               mission_s=float(metrics.get("mission_time_s") or (b.ended_at or _mission_now(origin, scale))),
               explored=metrics.get("explored_fraction"), restarts=summary.get("restarts", []),
               rejects=rejects, server_incarnations=len(by_epoch), time_scale=scale,
               seq={k2: metrics.get(k2) for k2 in ("observation_seq_gaps", "observation_seq_duplicates",
                                                    "observation_seq_jumps", "observation_seq_collisions",
                                                    "observation_seq_reverts", "observation_sender_restarts",
                                                    "observation_epoch_conflicts", "observation_epoch_stale",
                                                    "observation_epoch_reclaims", "pose_resyncs")})
    # observations: sent (seen, plus holes in an epoch's seq range), applied (journal)
    sent, unseen, lost, lost_list = 0, 0, 0, []
    sent_entries, applied_entries = 0, 0
    for (rid, ep), seqs in b.sent.items():
        lo, hi = min(seqs), max(seqs)
        for s in range(lo, hi + 1):
            sent += 1
            if s not in seqs:
                unseen += 1
            applied = (rid, ep, s) in jt.applied
            if not applied:
                lost += 1
                lost_list.append((rid, ep, s, seqs.get(s)))
            elif s in seqs:
                sent_entries += b.sent_entries.get((rid, ep, s), 0)
    real_applied = {a for a in jt.applied if (a[0], a[1]) in b.sent}
    res.update(obs_sent=sent, obs_unseen=unseen, obs_lost=lost, obs_applied=len(real_applied),
               lost_examples=[(r, f"{e:08x}", s, None if t is None else round(t - t0, 1),
                               _cause(run_dir, r, s, t, res["faults"], summary.get("restarts", []), scale))
                              for r, e, s, t in lost_list[:12]],
               forged=dict(b.forged), forged_obs_applied=len(b.forged_xz & jt.entries),
               forged_pose_applied=_forged_poses_in_trajectories(run_dir, b.forged_pose_xz),
               pose_stale=dict(b.stale), prox_silent=dict(hw.longest), hil_polls=hw.polls,
               agents={rid: _agent_counters(run_dir, rid) for rid in range(1, args.robots + 1)},
               explored_series=[(t_offset + t, f) for t, f in b.explored[::10]],
               t0=t0)
    return res


def _read_metrics(run_dir: Path, by_epoch: dict) -> None:
    try:
        m = json.loads((run_dir / "metrics.json").read_text())
        by_epoch[m.get("epoch", 0)] = m
    except (OSError, ValueError):
        pass


def _cause(run_dir: Path, rid: int, seq: int, seen: float | None, faults: list, restarts: list,
           scale: float) -> str:
    """Why an observation was not applied: the state server's log line rejecting it, else the
    state server being down then, else the faults in the 10 mission s before it."""
    try:
        log = (run_dir / "logs" / "state_server.log").read_text(errors="replace")
        m = re.search(rf"rejected input: (\w+): mas/obs/{rid}: seq {seq} after (\d+)", log)
        if m:
            return f"rejected as {m.group(1)} (after seq {m.group(2)})"
    except OSError:
        pass
    if seen is None:
        return "never seen on the bus"
    for r in restarts:
        if r["component"] == "state_server" and r["died_at_mission_s"] - 2 <= seen <= \
                r["died_at_mission_s"] + (r.get("recovery_s") or 60) * scale + 5:
            return f"state server down (killed at {r['died_at_mission_s']:.0f} s)"
    near = [f.label() + f" at {f.at:.0f} s" for f in faults if f.at - 1 <= seen <= f.at + 10 + f.duration]
    return "near " + ", ".join(near) if near else "no fault near"


def _forged_poses_in_trajectories(run_dir: Path, forged: set) -> int:
    want = {(round(x, 3), round(z, 3)) for x, z in forged}
    n = 0
    try:
        with open(run_dir / "trajectories.csv") as f:
            next(f)
            for ln in f:
                p = ln.split(",")
                if (round(float(p[3]), 3), round(float(p[4]), 3)) in want:
                    n += 1
    except (OSError, StopIteration, ValueError, IndexError):
        pass
    return n


# ---- report ---------------------------------------------------------------------------------
def report(results: list[dict], args, out: Path, timeline: list) -> dict:
    tot = lambda k: sum(r.get(k, 0) or 0 for r in results)
    total_s = sum(r.get("mission_s", 0) for r in results)
    rejects: dict[str, int] = {}
    for r in results:
        for k, v in r.get("rejects", {}).items():
            rejects[k] = rejects.get(k, 0) + v
    by_class = {c: sum(1 for r in results for f in r["faults"] if f.kind == c and not f.result.startswith("failed"))
                for c in CLASSES}
    print("\n==== soak figures ====")
    print(f"missions {len(results)}, mission time {total_s / 60:.1f} min, "
          f"time scales {sorted({r.get('time_scale') for r in results if r.get('time_scale')})}")
    print("faults injected: " + ", ".join(f"{c} {n}" for c, n in by_class.items()))
    for r in results:
        print(f"  mission {r['mission']}: {r['outcome']}; {r.get('mission_s', 0):.0f} mission s, explored "
              f"{(r.get('explored') or 0) * 100:.1f} %, {len(r['faults'])} faults")
    print(f"observations: real sent {tot('obs_sent')}, applied {tot('obs_sent') - tot('obs_lost')}, lost "
          f"{tot('obs_lost')} (of which never seen on the bus {tot('obs_unseen')})")
    for r in results:
        if r.get("obs_lost"):
            print(f"  mission {r['mission']}: lost {r['obs_lost']}, first ones (robot, epoch, seq, mission s seen, why):")
            for x in r["lost_examples"]:
                print(f"    {x}")
    print("rejected by the state server: " + (", ".join(f"{k} {v}" for k, v in sorted(rejects.items())) or "none"))
    seqk = {}
    for r in results:
        for k, v in (r.get("seq") or {}).items():
            seqk[k] = seqk.get(k, 0) + (v or 0)
    print("sequence counters: " + ", ".join(f"{k} {v}" for k, v in seqk.items()))
    forged = {}
    for r in results:
        for k, v in r.get("forged", {}).items():
            forged[k] = forged.get(k, 0) + v
    print("hostile peer sent: " + ", ".join(f"{k} {v}" for k, v in forged.items()))
    print(f"forged applied: observation entries {tot('forged_obs_applied')}, poses {tot('forged_pose_applied')}")
    worst_pose = max(((a, t, r["mission"], rid) for r in results for rid, (a, t) in r.get("pose_stale", {}).items()),
                     default=(0.0, 0.0, 0, 0))
    worst_prox = max(((a, t, r["mission"], rid) for r in results for rid, (a, t) in r.get("prox_silent", {}).items()),
                     default=(0.0, 0.0, 0, 0))
    faults_of = {r["mission"]: r["faults"] for r in results}

    def near(w):
        fs = [f.label() + f" at {f.at:.0f} s" for f in faults_of.get(w[2], [])
              if f.robot in (0, w[3]) and f.at - 2 <= w[1] <= f.at + f.duration + 5]
        return "; near " + ", ".join(fs) if fs else "; no fault near"
    worst_agent = max(((c.get("oldest_pose_driven_s_max", 0.0), r["mission"], rid) for r in results
                       for rid, c in r.get("agents", {}).items()), default=(0.0, 0, 0))
    print(f"oldest pose a robot drove on, by its agent host's clock (the age at which a stale pose stopped it): "
          f"{worst_agent[0]:.3f} mission s (robot {worst_agent[2]}, mission {worst_agent[1]}; bound "
          f"{POSE_DRIVE_BOUND_S:g} s: {MAX_POSE_AGE_S} s plus the lease's transit and the HIL's lag)")
    print(f"longest drive on a stale pose as the monitor saw it (its own delays included: an upper bound): "
          f"{worst_pose[0]:.2f} mission s (robot {worst_pose[3]}, mission "
          f"{worst_pose[2]} at {worst_pose[1]:.0f} s{near(worst_pose)}; bound {MAX_POSE_AGE_S} s)")
    print(f"longest drive with no byte reaching the host (HIL, 0.1 s wall polls): {worst_prox[0]:.2f} mission s "
          f"(robot {worst_prox[3]}, mission {worst_prox[2]} at {worst_prox[1]:.0f} s{near(worst_prox)})")
    silent = sorted(((a, t, r["mission"], rid) for r in results for rid, (a, t) in r.get("prox_silent", {}).items()),
                    reverse=True)
    for w in silent[:6]:
        print(f"  robot {w[3]} mission {w[2]} at {w[1]:.0f} s: {w[0]:.2f} s{near(w)}")
    ag = {}
    for r in results:
        for c in r.get("agents", {}).values():
            for k, v in c.items():
                ag[k] = max(ag.get(k, 0), v) if k.endswith("max") else ag.get(k, 0) + v
    print("agents' link counters: " + ", ".join(f"{k} {v:g}" for k, v in ag.items()))
    rs = [x for r in results for x in r.get("restarts", [])]
    print(f"restarts {len(rs)}: " + "; ".join(
        f"{x['component']} at {x['died_at_mission_s']:.0f} s back after "
        + (f"{x['recovery_s']:.1f} s wall" if x.get("recovery_s") is not None else f"NEVER ({x.get('error')})")
        for x in rs))
    completed = sum(1 for r in results if r["outcome"] == "completed")
    targets = {
        "every mission completes": completed == len(results),
        "0 real observations lost": tot("obs_lost") == 0,
        "0 forged applied": tot("forged_obs_applied") + tot("forged_pose_applied") == 0,
        f"no drive on a pose older than {POSE_DRIVE_BOUND_S:g} s (agents' clocks)": worst_agent[0] <= POSE_DRIVE_BOUND_S,
    }
    print("targets: " + "; ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in targets.items()))
    figures = {"missions": len(results), "completed": completed, "mission_minutes": round(total_s / 60, 1),
               "faults": by_class, "obs_sent": tot("obs_sent"), "obs_applied": tot("obs_applied"),
               "obs_lost": tot("obs_lost"), "rejects": rejects, "seq": seqk, "forged": forged,
               "forged_applied": tot("forged_obs_applied") + tot("forged_pose_applied"),
               "pose_stale_max_s": round(worst_pose[0], 3), "oldest_pose_driven_s": round(worst_agent[0], 3),
               "prox_silent_drive_max_s": round(worst_prox[0], 3),
               "agents": ag, "restarts": rs, "targets": targets,
               "outcomes": [r["outcome"] for r in results]}
    (out / "soak.json").write_text(json.dumps(figures, indent=1, default=str))
    plot(results, timeline, Path(args.plot))
    return figures


def plot(results, timeline, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, axf) = plt.subplots(2, 1, figsize=(11, 5.2), sharex=True, height_ratios=[1.2, 1])
    off = 0.0
    for r in results:
        s = r.get("explored_series") or []
        if s:
            ax.plot([t / 60 for t, _ in s], [f * 100 for _, f in s], color="tab:blue", lw=1.2)
        ax.axvline(off / 60, color="0.8", lw=0.8)
        ok = r.get("outcome") == "completed"
        ax.text(off / 60 + 0.05, 93, f"{r['mission']}: {'completed' if ok else r.get('outcome', '?')[:30]}",
                fontsize=7, color="tab:green" if ok else "tab:red")
        for x in r.get("restarts", []):
            axf.scatter([(off + x["died_at_mission_s"]) / 60], [len(CLASSES)], marker="v", s=18, color="k")
        off += r.get("mission_s", 0)
    ax.set_ylabel("explored, %")
    ax.set_ylim(0, 100)
    ax.set_title("soak: explored fraction of each mission (missions back to back) and the faults injected")
    colours = dict(zip(CLASSES, plt.cm.tab10.colors))
    for i, c in enumerate(CLASSES):
        ts = [t / 60 for t, k in timeline if k == c]
        axf.scatter(ts, [i] * len(ts), marker="|", s=90, color=colours[c])
    axf.set_yticks(range(len(CLASSES) + 1), [*CLASSES, "restart"], fontsize=7)
    axf.set_ylim(-0.7, len(CLASSES) + 0.7)
    axf.set_xlabel("mission time, min")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"plot {path}")


def _save(out: Path, results: list[dict], timeline: list) -> None:
    rows = [{**r, "faults": [vars(f) for f in r["faults"]]} for r in results]
    (out / "results.json").write_text(json.dumps({"results": rows, "timeline": timeline}, default=str))


def _load(out: Path) -> tuple[list[dict], list]:
    d = json.loads((out / "results.json").read_text())
    for r in d["results"]:
        r["faults"] = [Fault(**f) for f in r["faults"]]
        for k in ("pose_stale", "prox_silent", "agents"):
            r[k] = {int(a): b for a, b in (r.get(k) or {}).items()}
    return d["results"], [tuple(t) for t in d["timeline"]]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=30.0, help="mission minutes in all (default 30)")
    p.add_argument("--quick", action="store_true",
                   help="about 3 mission minutes: one mission to 50 %%, faults every 8 mission s")
    p.add_argument("--robots", type=int, default=3)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--time-scale", default="auto")
    p.add_argument("--completion", type=float, default=0.8)
    p.add_argument("--time-limit", type=float, default=1200.0, help="mission s of one mission (default 1200)")
    p.add_argument("--fault-gap", type=float, default=12.0, help="mean mission s between faults (default 12)")
    p.add_argument("--forge-run-events", action="store_true",
                   help="the hostile peer also forges abort and complete events (ends a mission on the open bus)")
    p.add_argument("--out", default=None, help="folder of the missions (default runs/soak/<time>)")
    p.add_argument("--plot", default=str(ROOT / "docs" / "figures" / "soak.png"))
    p.add_argument("--report-only", metavar="DIR", default=None,
                   help="print the figures and the plot again from a soak folder's results.json")
    args = p.parse_args(argv)
    if args.report_only:
        results, timeline = _load(Path(args.report_only))
        figures = report(results, args, Path(args.report_only), timeline)
        return 0 if all(figures["targets"].values()) else 1
    if args.quick:
        args.minutes, args.fault_gap = min(args.minutes, 3.0), min(args.fault_gap, 8.0)
        args.completion = min(args.completion, 0.5)
    def _interrupt(*_):
        raise KeyboardInterrupt
    # Ctrl-C or SIGTERM (also when started in the background, where SIGINT is ignored) stops the
    # running mission cleanly and prints the figures so far.
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    out = Path(args.out or ROOT / "runs" / "soak" / time.strftime("%Y%m%d-%H%M%S"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"soak: {args.minutes:g} mission minutes, {args.robots} robots, faults every {args.fault_gap:g} mission s "
          f"on average, seed {args.seed}, folder {out}", flush=True)
    results, timeline, t_off, k = [], [], 0.0, 1
    wall0 = time.monotonic()
    try:
        while t_off < args.minutes * 60:
            r = run_mission(k, args, out, t_off, timeline)
            results.append(r)
            if "mission_s" not in r:
                break
            t_off += r["mission_s"]
            k += 1
    except KeyboardInterrupt:
        print("\ninterrupted: figures of the missions so far")
    print(f"wall time {time.monotonic() - wall0:.0f} s")
    _save(out, results, timeline)
    figures = report(results, args, out, timeline)
    return 0 if all(figures["targets"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
