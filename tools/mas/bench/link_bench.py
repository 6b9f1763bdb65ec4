"""Figures of the robot link (a benchmark, not a test): for 1 to 6 robots under the HIL's
`bluetooth` and `ideal` link profiles, streaming and polling side by side, one full-stack run
each (`epuck-mas sim`: HIL stub, state server, tracking bridge, agent hosts on real ptys), per
robot: camera frames per mission second, proximity age at use (median, p99) and the share of
the robot-to-host wire used; and what the profile's throughput allows a 40x40 colour stream.

    python tools/mas/bench/link_bench.py [--robots 1-6] [--profiles bluetooth,ideal]
                                         [--modes stream,poll] [--mission 40] [--quick]
                                         [--out runs/link_bench] [--plot docs/figures/link_bench.png]

Where each figure comes from:
- frames/s: the agent host's status lines (`frames received N` by the link at mission `t=`,
  once a second), the least-squares slope of the count from the end of --warmup to the last
  line before the stop (the rise between the two ends alone is off by up to a frame at each);
  `used/s` the same for `images N`, the frames the control steps used (one per step at most);
- proximity age from the robot's sample: the agent host's `from the robot's sample median M p99 P
  max X` (mission ms from when the robot sampled it, as the host reads the robot's clock off
  the sensor packets' period, to the control step that uses it; polling: from the request);
- proximity age: the agent host's `prox age ms median M p99 P` (mission ms from the sample's
  arrival on the host to the control step that uses it, every step of the run; the link's
  one-way transit comes on top: --transit measures it on the robot's clock, the step counters
  of a robot driving at 1000 steps/s, streaming paced as the agent host paces it: at 95 % of
  the profile's throughput, where the agent host's measurement of the arriving bytes settles,
  host/agent_host/link/tests/test_hil_stream_pace.cpp; and the age at use of a 10 Hz control
  step that takes the newest sample, from the robot's sample);
- link errors: the agent host's `errors N` (timeouts, garbage, hang-ups, reconnects): a run
  with errors lost link time, and its figures show it;
- wire share: the HIL's per-robot count of bytes delivered to the host (control socket
  `status`), over the sim time after --warmup, against the slower of the UART (11520 B/s) and the
  profile's throughput;
- allowed frame rate: the profile's throughput less the sensor packets (20 per second, 22 bytes
  each, serial.md section 9) over one frame and its chunk framing (8 bytes per chunk, chunks
  sized to end at the next sensor packet at the slower of the UART and the profile's
  throughput: the pace of a robot streaming at the radio's rate).
Polling is forced with the agent option link.stream_rate_hz = 0 (an --agent-config file).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hil_stub.robot.profiles import load_profile  # noqa: E402
from scipy import stats  # noqa: E402
from mas_cli import components as C  # noqa: E402

UART = 11520.0                 # 115200 8N1, bytes/s
FRAME = 3 + 40 * 40 * 2        # -'I' reply of a 40x40 RGB565 window (serial.md 4.1)
SENSOR_PACKET = 6 + 16         # header 4 + proximity 12 + steps 4 + CRC 2
CHUNK_OVERHEAD = 6 + 2         # header, CRC, offset
STREAM_HZ = 20                 # the agent host's default link.stream_rate_hz (--stream-rate)
_STATUS = re.compile(r"status t=([0-9.]+)s .* images (\d+) ")
_RECEIVED = re.compile(r" frames received (\d+)")
_ERRORS = re.compile(r" errors (\d+) \(")
_AGE = re.compile(r"prox age ms median (\d+) p99 (\d+)")
_RAGE = re.compile(r"from the robot's sample median (\d+) p99 (\d+) max (\d+)")


def allowed_fps(profile, hz: int = STREAM_HZ) -> float:
    """Frames per second the profile's throughput leaves a 40x40 colour stream beside `hz`
    sensor packets per second (serial.md 9)."""
    wire = min(UART, profile.throughput)
    chunk = wire / hz - SENSOR_PACKET - CHUNK_OVERHEAD   # firmware: gaps at its pace
    per_frame = FRAME + CHUNK_OVERHEAD * math.ceil(FRAME / chunk)
    return (wire - hz * SENSOR_PACKET) / per_frame


def counts_arg(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += range(int(lo), int(hi or lo) + 1)
    return out


def agent_log(run_dir: str, rid: int) -> dict:
    """(mission t, frames received, frames used) of each status line but the one after the
    stop, and the last proximity-age figures, of one agent host's log."""
    pts, age, rage, errors = [], None, None, 0
    try:
        with open(os.path.join(run_dir, "logs", f"agent_host_{rid}.log"), encoding="utf-8", errors="replace") as f:
            for line in f:
                m = _STATUS.search(line)
                if m and "stopping" not in line:
                    got = _RECEIVED.search(line)
                    pts.append((float(m.group(1)), int(got.group(1)) if got else None, int(m.group(2))))
                    e = _ERRORS.search(line)
                    errors = int(e.group(1)) if e else errors
                    a = _AGE.search(line)
                    if a:
                        age = (int(a.group(1)), int(a.group(2)))
                    ra = _RAGE.search(line)
                    if ra:
                        rage = tuple(int(g) for g in ra.groups())
    except OSError:
        pass
    return {"status": pts[:-1], "age": age, "robot_age": rage, "errors": errors}     # the last line is the one after the stop


def rate(points: list[tuple[float, float]], t0: float, t1: float = math.inf) -> float | None:
    """Rise per second of a cumulative count between t0 and t1: the least-squares slope over
    every point (the rise between the two ends alone is off by up to one count at each end: a
    frame over 35 s is 0.03 frames/s). A count that falls was reset (the HIL's link counters
    restart with a robot reset): its new value is the rise."""
    pts = [p for p in points if t0 <= p[0] <= t1 and p[1] is not None]
    if len(pts) < 2 or pts[-1][0] - pts[0][0] <= 0:
        return None
    ts, total = [pts[0][0]], [0.0]
    for a, b in zip(pts, pts[1:]):
        ts.append(b[0])
        total.append(total[-1] + (b[1] - a[1] if b[1] >= a[1] else b[1]))
    return float(stats.linregress(ts, total).slope)


def one_run(n: int, profile: str, mode: str, a, out: str, attempt: int = 1) -> list[dict]:
    run_dir = os.path.join(out, f"{profile}_{mode}_{n}")
    shutil.rmtree(run_dir, ignore_errors=True)      # this bench's own folder: figures of this run only
    argv = [sys.executable, "-m", "mas_cli", "sim", "--robots", str(n), "--time-scale", str(a.time_scale),
            "--time-limit", str(a.mission), "--link-profile", profile, "--seed", str(a.seed),
            "--run-dir", run_dir, "--quiet"]
    if mode == "poll" or a.stream_rate != STREAM_HZ:
        cfg = os.path.join(out, f"{mode}.toml")
        with open(cfg, "w", encoding="utf-8") as f:
            f.write(f"# link_bench.py: {mode} (0 polls even with our firmware)\n[link]\n"
                    f"stream_rate_hz = {0 if mode == 'poll' else a.stream_rate}\n")
        argv += ["--agent-config", cfg]
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    hil: list[tuple[float, dict[int, int], dict[int, int]]] = []
    control = None
    hil_log = os.path.join(run_dir, "logs", "hil_stub.log")
    while proc.poll() is None:
        time.sleep(1.0)
        if control is None and os.path.exists(hil_log):
            with open(hil_log, encoding="utf-8", errors="replace") as f:
                control = C.hil_control_path(f.read().splitlines())
        st = C.hil_status(control) if control else None
        if st:
            hil.append((float(st["sim_time"]), {int(r["id"]): int(r["link"]["to_host"]) for r in st["robots"]},
                        {int(r["id"]): int(r["link"].get("pty_overflow", 0)) for r in st["robots"]}))
    output = proc.stdout.read()
    wall = time.monotonic() - t0
    try:
        with open(os.path.join(run_dir, "summary.json"), encoding="utf-8") as f:
            result = json.load(f).get("result", "")
    except (OSError, ValueError):
        result = "no summary"
    if result in ("failed to start", "no summary") and attempt < 2:
        print(f"  {profile} {mode} {n} robots: {result}, once more; its output:\n{output}", flush=True)
        return one_run(n, profile, mode, a, out, attempt + 1)
    prof = load_profile(profile)
    wire = min(UART, prof.throughput)
    rows = []
    for rid in range(1, n + 1):
        lg = agent_log(run_dir, rid)
        fps = rate([(t, rx) for t, rx, _ in lg["status"]], a.warmup)
        used = rate([(t, u) for t, _, u in lg["status"]], a.warmup)
        # The HIL's sim time starts before the agent host: its warm-up starts with the robot's
        # first kilobyte to the host (the boot banner is less).
        series = [(t, c.get(rid, 0)) for t, c, _ in hil]
        begun = next((t for t, b in series if b > 1000), None)
        # until the mission's end (the agent's last status line), not into the shutdown
        span = lg["status"][-1][0] - a.warmup if lg["status"] else 0
        bps = rate(series, begun + a.warmup, begun + a.warmup + span) if begun is not None else None
        overflow = [o.get(rid, 0) for _, _, o in hil]
        rows.append({"profile": profile, "mode": mode, "robots": n, "robot": rid,
                     "frames_per_s": None if fps is None else round(fps, 3),
                     "frames_used_per_s": None if used is None else round(used, 3),
                     "pty_overflow_bytes": overflow[-1] if overflow else None,
                     "link_errors": lg["errors"],
                     "allowed_fps": round(allowed_fps(prof, a.stream_rate), 3),
                     "prox_age_median_ms": lg["age"][0] if lg["age"] else None,
                     "prox_age_p99_ms": lg["age"][1] if lg["age"] else None,
                     "robot_age_median_ms": lg["robot_age"][0] if lg["robot_age"] else None,
                     "robot_age_p99_ms": lg["robot_age"][1] if lg["robot_age"] else None,
                     "robot_age_max_ms": lg["robot_age"][2] if lg["robot_age"] else None,
                     "wire_share": None if bps is None else round(bps / wire, 4),
                     "wall_s": round(wall, 1)})
    if not rows or all(r["frames_per_s"] is None for r in rows):
        print(f"  run {run_dir} gave no figures; its output:\n{output}", flush=True)
    return rows


def stream_budget(prof) -> int:
    """The -'s' byte budget (100 B/s units, 0 the wire) the agent host settles on behind a radio:
    95 % of the bytes that arrive, which is the radio's throughput."""
    return 0 if not prof.radio or prof.throughput >= UART else max(10, int(0.95 * prof.throughput // 100))


def transit(profile: str, seconds: float, hz: int = STREAM_HZ, paced: bool = True) -> dict:
    """Robot-to-host transit of streamed sensor packets, on the robot's own clock: one HIL robot
    (in this process) drives at 1000 steps/s, so a packet's step counter says when the robot
    sampled it, to the millisecond, and packets are stamped with the HIL's sim time when they
    are read (a loaded machine's HIL falls behind the wall clock: that is not the link's
    transit; the probe's own late reads still count). The robot streams paced as the agent host paces it
    (stream_budget). Returns the transit above the fastest packet (median, p99, max; ms), the
    age of the newest sample at a control step, counted from the robot's sample
    (median, p99, max; ms, above the fastest packet too), and the host's byte rate. The
    fastest packet's own transit is its 22 bytes on the UART (1.9 ms) plus the profile's
    latency draw (at least 0)."""
    from hil_stub.stub import start_world
    from hil_stub.world.loader import default_world
    from mas_protocol import serial as sp
    import serial as pyserial
    w = default_world()
    w.robots = w.robots[:1]
    budget = stream_budget(load_profile(profile)) if paced else None
    st = start_world(world=w, time_scale=1.0, link_profile=profile, vrpn_port=None)
    rows, nbytes = [], 0
    try:
        port = pyserial.serial_for_url(str(st.robot(1).pty.link_path), baudrate=115200, timeout=0.05)
        drive = sp.encode_batch([("D", 1000, 1000)])
        port.write(b"\x00\r")
        time.sleep(0.5)
        port.reset_input_buffer()
        port.write(drive + sp.stream_command(hz, budget=budget))
        rx = sp.StreamReceiver()
        t0 = time.monotonic()
        next_drive = t0
        while time.monotonic() - t0 < seconds:
            data = port.read(port.in_waiting or 1)
            now = time.monotonic()
            nbytes += len(data) if now - t0 > 2 else 0
            for pk in rx.feed(data):
                f = pk.fields()
                if pk.type == sp.ST_SENSORS and "steps" in f:   # the first 2 s: for the fastest only
                    rows.append((st.sim_time(), f["steps"][0], now - t0 > 2))  # the robot's clock, not the wall's
            if now >= next_drive:            # the speed again, as the agent host does each step
                port.write(drive)
                next_drive = now + 0.1
        port.write(sp.STREAM_STOP)
        port.close()
    finally:
        st.stop()
    off, prev, x = 0, None, []
    for t, steps, _ in rows:                 # unwrap the 16-bit counter
        if prev is not None and steps - prev < -32768:
            off += 65536
        prev = steps
        x.append(t - (steps + off) / 1000.0)
    # The fastest packet may be one of the first (a radio that backs up is empty at the start);
    # the figures are of the packets after the first 2 s.
    fastest = min(x)
    keep = [i for i, r in enumerate(rows) if r[2]]
    rows, x = [rows[i][:2] for i in keep], [x[i] for i in keep]
    if len(x) < 20:
        return {}
    ex = sorted((v - fastest) * 1000.0 for v in x)
    # A control step takes the newest sample: its age from the robot's sample (the sample's
    # arrival less its transit above the fastest packet), for a step at any moment (every 7 ms,
    # which no sensor period divides: the steps' phase to the packets is uniform).
    sampled = [t_ - (v - fastest) for (t_, _), v in zip(rows, x)]
    ages, k, t = [], 0, rows[0][0] + 0.1
    while t < rows[-1][0]:
        while k + 1 < len(rows) and rows[k + 1][0] <= t:
            k += 1
        ages.append((t - sampled[k]) * 1000.0)
        t += 0.007
    ages.sort()
    return {"profile": profile, "packets": len(ex), "budget_bps": (budget or 0) * 100, "median_ms": round(statistics.median(ex), 1),
            "p99_ms": round(ex[int(0.99 * (len(ex) - 1))], 1), "max_ms": round(ex[-1], 1),
            "use_median_ms": round(statistics.median(ages), 1), "use_p99_ms": round(ages[int(0.99 * (len(ages) - 1))], 1),
            "use_max_ms": round(ages[-1], 1), "bytes_per_s": round(nbytes / (seconds - 2))}


def fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def plot(rows: list[dict], path: str, title: str) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    keys = sorted({(r["profile"], r["mode"]) for r in rows}, key=lambda k: (k[0], k[1] != "stream"))
    colour = {p: f"C{i}" for i, p in enumerate(dict.fromkeys(k[0] for k in keys))}
    right = max(r["robots"] for r in rows) + 0.1
    # the age from the robot's sample where the agent hosts report it, else from the arrival
    age_key = "robot_age_p99_ms" if any(r.get("robot_age_p99_ms") is not None for r in rows) else "prox_age_p99_ms"
    for prof, mode in keys:
        sel = [r for r in rows if r["profile"] == prof and r["mode"] == mode]
        ns = sorted({r["robots"] for r in sel})
        style = dict(color=colour[prof], marker="o" if mode == "stream" else "s",
                     linestyle="-" if mode == "stream" else "--", label=f"{prof}, {mode}")
        for ax, key, scale in ((axes[0], "frames_per_s", 1.0), (axes[1], age_key, 1.0),
                               (axes[2], "wire_share", 100.0)):
            ys = []
            for n in ns:
                vals = [r.get(key) for r in sel if r["robots"] == n and r.get(key) is not None]
                pick = max if key == age_key else statistics.mean   # the worst robot's age
                ys.append(pick(vals) * scale if vals else float("nan"))
            ax.plot(ns, ys, **style)
    for prof in sorted({r["profile"] for r in rows}):
        fps = next(r["allowed_fps"] for r in rows if r["profile"] == prof)
        axes[0].axhline(fps, color=colour[prof], linewidth=0.8, linestyle=":")
        axes[0].annotate(f"{prof} allows {fps:.2f}", (right, fps), fontsize=8, va="top", ha="right",
                         color=colour[prof])
    axes[0].axhline(2.5, color="k", linewidth=0.6, linestyle="-.")
    axes[0].annotate("thesis 2.5", (right, 2.5), fontsize=8, va="bottom", ha="right")
    axes[1].axhline(100, color="r", linewidth=0.8, linestyle=":")
    axes[1].annotate("target 100 ms", (right, 100), fontsize=8, va="bottom", ha="right", color="r")
    axes[2].axhline(95, color="k", linewidth=0.6, linestyle=":")
    for ax in axes:
        ax.set_xticks(sorted({r["robots"] for r in rows}))
    for ax, label in zip(axes, ("camera frames per mission s (mean per robot)",
                                "proximity age at use, p99, worst robot (mission ms)" +
                                ("\nfrom the robot's sample" if age_key == "robot_age_p99_ms" else ""),
                                "robot-to-host wire used (%)")):
        ax.set_xlabel("robots")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def replot(path_json: str, path_png: str) -> None:
    """The figure again from a finished run's link_bench.json (--replot)."""
    with open(path_json, encoding="utf-8") as f:
        d = json.load(f)
    plot(d["rows"], path_png, f"link benchmark: full stack at x{d['time_scale']:g}, {d['mission_s']:g} s missions, "
                              f"40x40 RGB565, {d['cpus']} CPUs, load {d['load_before'][0]:.1f}-{d['load_after'][0]:.1f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=counts_arg, default=None, help="e.g. 1-6 or 1,3 (default 1-6)")
    ap.add_argument("--profiles", default="bluetooth,ideal", help="link profiles (names or files)")
    ap.add_argument("--modes", default="stream,poll")
    ap.add_argument("--mission", type=float, default=None, help="mission seconds per run (default 40)")
    ap.add_argument("--warmup", type=float, default=5.0, help="mission seconds left out at the start")
    ap.add_argument("--time-scale", type=float, default=1.0, help="x1: the links' figures as on a robot")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--stream-rate", type=int, default=STREAM_HZ, help="link.stream_rate_hz when streaming (20..100)")
    ap.add_argument("--quick", action="store_true", help="to try it: robots 1 and 3, 15 s missions")
    ap.add_argument("--transit", type=float, default=12.0,
                    help="wall s of the per-profile transit probe (one HIL robot in this process; 0: none)")
    ap.add_argument("--out", default="runs/link_bench")
    ap.add_argument("--plot", default=None, help="figure path (default <out>/link_bench.png)")
    ap.add_argument("--replot", metavar="JSON", default=None, help="only draw --plot from a finished run's json")
    a = ap.parse_args()
    if a.replot:
        replot(a.replot, a.plot or os.path.join(os.path.dirname(a.replot), "link_bench.png"))
        return 0
    a.robots = a.robots or ([1, 3] if a.quick else list(range(1, 7)))
    a.mission = a.mission or (15.0 if a.quick else 40.0)
    if not 20 <= a.stream_rate <= 100:
        ap.error("--stream-rate: 20..100 (the firmware's range)")
    modes = a.modes.split(",")
    bad = [m for m in modes if m not in ("stream", "poll")]
    if bad:
        ap.error(f"--modes: {bad[0]!r} is not stream or poll")
    profiles = a.profiles.split(",")
    for p in profiles:
        load_profile(p)                      # a bad name or file fails here, before any run
    os.makedirs(a.out, exist_ok=True)
    load0 = os.getloadavg()
    rows: list[dict] = []
    runs = [(n, p, m) for p in profiles for n in a.robots for m in modes]
    for i, (n, p, m) in enumerate(runs, 1):
        got = one_run(n, p, m, a, a.out)
        rows += got
        fps = [r["frames_per_s"] for r in got if r["frames_per_s"] is not None]
        print(f"[{i}/{len(runs)}] {p:9} {m:6} {n} robots: frames/s {fmt(min(fps) if fps else None, '.2f')}"
              f"..{fmt(max(fps) if fps else None, '.2f')} (allows {got[0]['allowed_fps']:.2f}), "
              f"wall {got[0]['wall_s']} s, load {os.getloadavg()[0]:.1f}", flush=True)
    transits = [t for t in (transit(p, a.transit, a.stream_rate) for p in profiles if a.transit > 0) if t]
    load1 = os.getloadavg()
    with open(os.path.join(a.out, "link_bench.json"), "w", encoding="utf-8") as f:
        json.dump({"rows": rows, "transit": transits, "load_before": load0, "load_after": load1, "cpus": os.cpu_count(),
                   "mission_s": a.mission, "warmup_s": a.warmup, "time_scale": a.time_scale}, f, indent=2)
    print(f"\n{a.mission:g} mission s per run at x{a.time_scale:g}, first {a.warmup:g} s left out, "
          f"streams at {a.stream_rate} Hz; "
          f"{os.cpu_count()} CPUs, load average {load0[0]:.1f} before, {load1[0]:.1f} after")
    print(f"{'profile':10} {'mode':6} {'N':>2} {'robot':>5} {'frames/s':>8} {'of allowed':>10} {'used/s':>6} "
          f"{'prox age med':>12} {'p99 ms':>6} {'from sample med':>15} {'p99':>4} {'max':>4} {'wire':>6} "
          f"{'pty lost':>8} {'link errors':>11}")
    for r in rows:
        share = r["frames_per_s"] / r["allowed_fps"] if r["frames_per_s"] is not None else None
        print(f"{r['profile']:10} {r['mode']:6} {r['robots']:2d} {r['robot']:5d} {fmt(r['frames_per_s'], '8.2f')} "
              f"{fmt(share, '10.0%')} {fmt(r['frames_used_per_s'], '6.2f')} {fmt(r['prox_age_median_ms'], '12d')} "
              f"{fmt(r['prox_age_p99_ms'], '6d')} {fmt(r.get('robot_age_median_ms'), '15d')} "
              f"{fmt(r.get('robot_age_p99_ms'), '4d')} {fmt(r.get('robot_age_max_ms'), '4d')} "
              f"{fmt(r['wire_share'], '6.0%')} {fmt(r['pty_overflow_bytes'], '8d')} "
              f"{fmt(r['link_errors'], '11d')}")
    print("\ntargets (streaming): proximity age p99 <= 100 ms; ideal >= 3.4 frames/s and >= 95 % of the wire; "
          "bluetooth >= 90 % of the allowed rate")
    for p in profiles:
        sel = [r for r in rows if r["profile"] == p and r["mode"] == "stream" and r["frames_per_s"] is not None]
        if not sel:
            continue
        worst = min(sel, key=lambda r: r["frames_per_s"])
        ages = [r["prox_age_p99_ms"] for r in sel if r["prox_age_p99_ms"] is not None]
        rages = [r["robot_age_max_ms"] for r in sel if r.get("robot_age_max_ms") is not None]
        rp99 = [r["robot_age_p99_ms"] for r in sel if r.get("robot_age_p99_ms") is not None]
        wires = [r["wire_share"] for r in sel if r["wire_share"] is not None]
        print(f"  {p}: slowest robot {worst['frames_per_s']:.2f} frames/s = "
              f"{worst['frames_per_s'] / worst['allowed_fps']:.0%} of the {worst['allowed_fps']:.2f} allowed "
              f"({worst['robots']} robots); proximity age p99 at most {max(ages) if ages else '-'} ms; "
              f"from the robot's sample p99 at most {max(rp99) if rp99 else '-'} ms, max {max(rages) if rages else '-'} ms; "
              f"wire {min(wires):.0%}..{max(wires):.0%}" if wires else "")
    for t in transits:
        pace = f"paced at {t['budget_bps']} B/s" if t.get("budget_bps") else "at the wire's pace"
        print(f"  {t['profile']} transit of sensor packets (robot clock, {t['packets']} packets, streaming with the "
              f"camera {pace}): above the fastest median {t['median_ms']} ms, p99 {t['p99_ms']} ms, max {t['max_ms']} ms; "
              f"age at a control step from the robot's sample median {t['use_median_ms']} ms, p99 {t['use_p99_ms']} ms, "
              f"max {t['use_max_ms']} ms; {t['bytes_per_s']} B/s")
    path = a.plot or os.path.join(a.out, "link_bench.png")
    plot(rows, path, f"link benchmark: full stack at x{a.time_scale:g}, {a.mission:g} s missions, "
                     f"40x40 RGB565, {os.cpu_count()} CPUs, load {load0[0]:.1f}-{load1[0]:.1f}")
    print(f"plot: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
