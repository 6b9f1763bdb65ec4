"""Do the two ways of running a mission agree? (A benchmark, not a test.) The same configuration
and seeds run through the full stack (`epuck-mas sim`: processes, ptys, Zenoh) and through the
batch simulator; prints each way's statistics of time to complete and distance driven, the
difference of the means with its 95 % interval and a permutation test, and plots both samples.

    python tools/mas/bench/agreement.py [--robots 3] [--seeds 1-10] [--time-scale auto]
                                        [--link-profile bluetooth] [--out runs/agreement]
                                        [--batch-start measured|together] [--reuse]
                                        [--batch-pace measured|none|BPS]

The batch models the full stack's link: the camera rate and the frames' transfer delay follow
the link profile (batch_sim.mission.camera_link), so both ways see what the robot can send. Each
full-stack robot starts when its agent host is up (one after another, each after its IR
calibration: about 2.6, 5.3 and 8.0 mission s for three); the batch starts its robots at the
times the same seed's full-stack run measured (--batch-start together: all at 0), and its
camera frames come as over a stream paced at the budget the same seed's agent hosts logged
(--batch-pace: a fixed rate, or none for an unpaced stream).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from batch_sim import stats  # noqa: E402
from mas_protocol import bus  # noqa: E402
from batch_sim.mission import MissionSpec, camera_link, run_mission  # noqa: E402
from hil_stub.robot.profiles import load_profile  # noqa: E402
from hil_stub.world.loader import default_world  # noqa: E402

QUANTITIES = (("time_to_complete_s", "time to complete (mission s)"),
              ("total_distance_cm", "distance driven, all robots (cm)"))


def seeds_arg(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def pace_arg(text: str) -> float | str | None:
    if text in ("measured", "none"):
        return None if text == "none" else text
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a byte rate, 'measured' or 'none', not {text!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError("the byte rate must be > 0")
    return v


def run_health(run_dir: str, control_hz: float = 10.0) -> dict:
    """What slowed a full-stack run beside the model: mission seconds the agents stood still on a
    stale pose (older than the controller's limit) or a down link, summed over robots and read
    from the recorded telemetry (bus.mcap, one record per control step), and the link errors and
    the link's own stale-command stops (the agent logs' last status line). Also when each robot
    first moved (mission s, by robot id): the agent hosts start one after another, each after
    its IR calibration, so the robots start about 2.6 s apart."""
    from mcap.reader import make_reader
    stale = down = 0
    errors = 0
    start, moved = None, {}
    path = os.path.join(run_dir, "bus.mcap")
    if os.path.exists(path):
        last: dict[str, int] = {}
        try:
            with open(path, "rb") as f:
                for _schema, ch, msg in make_reader(f).iter_messages():
                    if ch.topic == "mas/event" and start is None:
                        try:
                            ev = bus.decode(msg.data, bus.Event)
                            start = ev.stamp - ev.mission_time
                        except bus.DecodeError:
                            pass
                        continue
                    if not ch.topic.startswith("mas/telemetry/"):
                        continue
                    try:
                        t = bus.decode(msg.data, bus.Telemetry)
                    except bus.DecodeError:
                        continue
                    if t.stop_reason & bus.STOP_RUN_COMPLETE:
                        continue
                    if t.speed_left or t.speed_right:
                        moved.setdefault(t.robot_id, t.stamp)
                    stale += bool(t.stop_reason & bus.STOP_POSE_STALE)
                    down += bool(t.stop_reason & bus.STOP_LINK_DOWN)
                    last[ch.topic] = t.link_errors
        except Exception as e:  # noqa: BLE001 - a cut recording (killed run) is reported, not fatal
            print(f"warning: {path}: telemetry unreadable ({type(e).__name__}: {e})", file=sys.stderr)
            stale = down = -1
        errors = sum(last.values())
    link_stale = 0
    paces = []
    logs = os.path.join(run_dir, "logs")
    for name in sorted(os.listdir(logs)) if os.path.isdir(logs) else []:
        if not name.startswith("agent_host_"):
            continue
        with open(os.path.join(logs, name), encoding="utf-8", errors="replace") as f:
            text = f.read()
        found = re.findall(r"stale stops (\d+)", text)
        link_stale += int(found[-1]) if found else 0
        paced = re.findall(r"pacing the robot at (\d+) B/s", text)
        if paced:
            paces.append(int(paced[-1]))
    first_move = [round(max(0.0, moved[r] - start), 2) for r in sorted(moved)] if start is not None else []
    return {"pose_stale_stop_s": round(stale / control_hz, 1), "link_down_stop_s": round(down / control_hz, 1),
            "link_errors": errors, "link_stale_stops": link_stale, "first_move_s": first_move,
            "stream_pace_bps": round(sum(paces) / len(paces)) if paces else None}


def full_stack(robots: int, seed: int, a, out: str) -> dict:
    run_dir = os.path.join(out, f"full_seed{seed}")
    t0 = time.monotonic()
    load0 = os.getloadavg()[0]
    old = reused(a, seed)
    if old is not None:
        return old
    if os.path.exists(run_dir):   # a run folder is resumed from its journal: keep the old one aside
        os.rename(run_dir, f"{run_dir}.old-{time.strftime('%Y%m%d-%H%M%S')}")
    rc = subprocess.call([sys.executable, "-m", "mas_cli", "sim", "--robots", str(robots), "--seed", str(seed),
                          "--completion", str(a.completion), "--time-scale", str(a.time_scale),
                          "--link-profile", a.link_profile,
                          "--time-limit", str(a.time_limit), "--run-dir", run_dir, "--quiet"]
                         + (["--no-camera"] if a.no_camera else []))
    metrics, lag, scale = {}, None, None
    if os.path.exists(os.path.join(run_dir, "metrics.json")):
        with open(os.path.join(run_dir, "metrics.json"), encoding="utf-8") as f:
            metrics = json.load(f)
    if os.path.exists(os.path.join(run_dir, "summary.json")):
        with open(os.path.join(run_dir, "summary.json"), encoding="utf-8") as f:
            summ = json.load(f)
            lag, scale = summ.get("world_max_lag_s"), summ.get("time_scale")
    return {"way": "full", "seed": seed, "rc": rc, "wall_s": round(time.monotonic() - t0, 1),
            "world_max_lag_s": lag, "time_scale": scale, "time_to_complete_s": metrics.get("time_to_complete_s"),
            "total_distance_cm": metrics.get("total", {}).get("distance_cm"),
            "load_before": round(load0, 2), "load_after": round(os.getloadavg()[0], 2), **run_health(run_dir)}


def reused(a, seed: int) -> dict | None:
    """--reuse: this seed's completed full-stack row of an earlier run into the same --out (its
    health re-read from its run folder), so only the batch side runs again."""
    if not a.reuse or seed not in a.previous:
        return None
    row = dict(a.previous[seed])
    row.update(run_health(os.path.join(a.out, f"full_seed{seed}")), reused=True)
    return row


def batch(robots: int, seed: int, a, full: dict | None) -> dict:
    t0 = time.monotonic()
    pace = a.batch_pace
    if pace == "measured":   # the budget the same seed's agent hosts paced their robots at
        pace = (full or {}).get("stream_pace_bps")
    every, delay = camera_link(load_profile(a.link_profile), pace_bps=pace)
    starts = tuple(full.get("first_move_s") or ()) if full and a.batch_start == "measured" else ()
    r = run_mission(MissionSpec(world=default_world(), robots=robots, seed=seed, completion=a.completion,
                                time_limit_s=a.time_limit, camera=not a.no_camera,
                                camera_every=every, camera_delay_steps=delay, start_s=starts))
    return {"way": "batch", "seed": seed, "rc": 0 if r.completed else 1, "wall_s": round(time.monotonic() - t0, 1),
            "world_max_lag_s": None, "time_to_complete_s": r.time_to_complete_s,
            "total_distance_cm": r.total_distance_cm, "start_s": list(starts), "pace_bps": pace}


def plot(rows: list[dict], comparisons: dict, path: str, title: str) -> None:
    fig, axes = plt.subplots(1, len(QUANTITIES), figsize=(9, 4))
    for ax, (key, label) in zip(axes, QUANTITIES):
        for i, way in enumerate(("full", "batch")):
            ys = [r[key] for r in rows if r["way"] == way and r[key] is not None]
            s = stats.summarise(ys)
            ax.plot([i] * len(ys), ys, "o", alpha=0.6, color=f"C{i}")
            if s.n > 1:
                ax.errorbar([i + 0.15], [s.mean], yerr=[s.ci95], fmt="_", color="k", capsize=6, markersize=14)
        ax.set_xticks([0, 1], ["full stack", "batch"])
        ax.set_xlim(-0.5, 1.5)
        ax.set_ylabel(label)
        c = comparisons.get(key)
        if c:
            ax.set_title(f"difference {c.diff:+.0f} +/- {c.diff_ci95:.0f}, p = {c.p_value:.2f}", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--seeds", type=seeds_arg, default=seeds_arg("1-5"), help="e.g. 1-5")
    ap.add_argument("--completion", type=float, default=0.75)
    ap.add_argument("--time-scale", default="auto", help="of the full-stack runs (default auto)")
    ap.add_argument("--link-profile", default="bluetooth", help="of the full stack; the batch models it")
    ap.add_argument("--time-limit", type=float, default=1800.0, help="mission s per run")
    ap.add_argument("--no-camera", action="store_true", help="both ways without cameras")
    ap.add_argument("--batch-start", choices=("measured", "together"), default="measured",
                    help="measured: each batch robot starts when the same seed's full-stack robot first "
                         "moved (the agent hosts start one after another); together: all at 0")
    ap.add_argument("--batch-pace", type=pace_arg, default="measured", metavar="BPS|measured|none",
                    help="the batch's camera as over a stream the host paces at BPS bytes/s; measured "
                         "(default): the mean of the budgets the same seed's agent hosts logged "
                         "('pacing the robot at N B/s'; unpaced when none did); none: unpaced")
    ap.add_argument("--reuse", action="store_true",
                    help="keep the completed full-stack runs of an earlier run into --out; run the batch again")
    ap.add_argument("--out", default="runs/agreement")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    a.previous = {}
    if a.reuse and os.path.exists(os.path.join(a.out, "agreement.json")):
        with open(os.path.join(a.out, "agreement.json"), encoding="utf-8") as f:
            a.previous = {r["seed"]: r for r in json.load(f) if r["way"] == "full" and r["rc"] == 0}
    rows = []
    total = 2 * len(a.seeds)
    for seed in a.seeds:
        full = None
        for way in ("full", "batch"):
            r = full = full_stack(a.robots, seed, a, a.out) if way == "full" else batch(a.robots, seed, a, full)
            rows.append(r)
            ttc = r["time_to_complete_s"]
            print(f"[{len(rows)}/{total}] {way:5} seed {seed}: time to complete "
                  f"{'-' if ttc is None else f'{ttc:.1f} s'}, distance {r['total_distance_cm'] or 0:.0f} cm, "
                  f"wall {r['wall_s']} s" + (f", x{r['time_scale']}, world lag {r['world_max_lag_s']} s, "
                                             f"load {r['load_before']}->{r['load_after']}, stopped on a stale "
                                             f"pose {r['pose_stale_stop_s']} s, link down {r['link_down_stop_s']} s, "
                                             f"link errors {r['link_errors']}, link stale stops "
                                             f"{r['link_stale_stops']}, first moves {r['first_move_s']} s"
                                             + (" (reused)" if r.get("reused") else "")
                                             if way == "full" else f", robots started at {r['start_s']} s, "
                                             f"camera as paced at {r['pace_bps'] or 'the wire/radio'} B/s"),
                  flush=True)
    with open(os.path.join(a.out, "agreement.json"), "w", encoding="utf-8") as f:
        json.dump(rows, f, indent=2)
    comparisons = {}
    setup = (f"{a.robots} robots, thesis arena, {a.completion:.0%} completion, seeds {a.seeds[0]}-{a.seeds[-1]}, "
             f"full stack at x{a.time_scale}, {a.link_profile} link, {'no cameras' if a.no_camera else 'cameras on'}")
    print(f"\n{setup}")
    print(f"{'quantity':20} {'way':6} {'n':>3} {'mean':>9} {'sd':>8} {'95% ci':>8}")
    failed = [f"{r['way']} seed {r['seed']}" for r in rows if r["rc"] != 0]
    if failed:
        print(f"left out (did not complete): {', '.join(failed)}")
    ok = [r for r in rows if r["rc"] == 0]
    full = [r for r in rows if r["way"] == "full"]
    if full:
        def mean(key):
            return sum(r[key] for r in full) / len(full)
        print(f"full stack per run: machine load (1 min) {mean('load_before'):.2f} before, "
              f"{mean('load_after'):.2f} after; stopped on a stale pose {mean('pose_stale_stop_s'):.1f} "
              f"robot-s, on a down link {mean('link_down_stop_s'):.1f} robot-s; link errors "
              f"{sum(r['link_errors'] for r in full)} in all, link stale-command stops "
              f"{sum(r['link_stale_stops'] for r in full)}")
    for key, _label in QUANTITIES:
        samples = {w: [r[key] for r in ok if r["way"] == w] for w in ("full", "batch")}
        for w, ys in samples.items():
            s = stats.summarise(ys)
            print(f"{key:20} {w:6} {s.n:3d} {s.mean:9.1f} {s.sd:8.1f} {s.ci95:8.1f}")
        try:
            c = comparisons[key] = stats.compare(samples["full"], samples["batch"])
        except ValueError as e:
            print(f"{key:20} not compared: {e}")
            continue
        print(f"{key:20} batch - full = {c.diff:+.1f} +/- {c.diff_ci95:.1f} (95 %), permutation p = "
              f"{c.p_value:.3f}{'' if c.exact else ' (sampled)'}")
    figure = os.path.join(a.out, "agreement.png")
    plot(ok, comparisons, figure, f"full stack vs batch: {setup}")
    print(f"plot: {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
