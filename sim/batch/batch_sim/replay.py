"""Replay a full-stack run's recorded bus (its bus.mcap) through agent_core's planner and compare
each agent's heading command (its telemetry) with what the planner makes of the same inputs:
the robot's newest pose, its peers' (robot id, position, heading) and the newest recorded map
with its visit plane, at the telemetry's stamp less `lag_s` (a telemetry message leaves at the
end of its control step, after the step's inputs were read).

This checks that the agent host and the bindings hand the controller the same kind of inputs
(pose heading, peers, map planes); a convention that differs between the two ways (a peer
heading, a missing visit plane, a map origin) shows as heading commands that do not match.
The state server records maps at records.mcap_map_hz (2 Hz by default) while agents get 10, so
a few per cent of planner steps differ for that alone; planner steps only (telemetry mode 1).

    python -m batch_sim.replay RUN_DIR [--geodesic on|off] [--lag-s 0.08]
"""
from __future__ import annotations

import argparse
import bisect
import math
import os
import sys
from collections import defaultdict
from dataclasses import dataclass

import agent_core as ac
from mas_protocol import bus


@dataclass
class RobotReplay:
    robot_id: int
    planner_steps: int = 0        # telemetry in planner mode with a map and a pose before it
    matched: int = 0              # heading command within tol_deg of the replayed one
    geodesic_steps: int = 0       # replayed steps whose cell term came from the geodesic field
    geodesic_matched: int = 0

    @property
    def share(self) -> float:
        return self.matched / self.planner_steps if self.planner_steps else float("nan")


def _latest(stamps: list[float], items: list, t: float):
    i = bisect.bisect_right(stamps, t) - 1
    return items[i] if i >= 0 else None


def read_bus(path: str):
    """(maps, poses, telemetry) from a run's bus.mcap, each sorted by stamp (mission clock of
    the server): maps [(stamp, MapMsg)], poses {id: [(stamp, Pose)]}, telemetry {id: [Telemetry]}."""
    from mcap.reader import make_reader
    maps, poses, tel = [], defaultdict(list), defaultdict(list)
    with open(path, "rb") as f:
        for _schema, ch, msg in make_reader(f).iter_messages():
            topic = ch.topic
            if topic == "mas/map" or topic.startswith("mas/pose/") or topic.startswith("mas/telemetry/"):
                try:
                    m = bus.decode(msg.data)
                except bus.DecodeError:
                    continue
                if topic == "mas/map":
                    maps.append((m.stamp, m))
                elif topic.startswith("mas/pose/"):
                    poses[m.robot_id].append((m.stamp, m))
                else:
                    tel[m.robot_id].append(m)
    maps.sort(key=lambda a: a[0])
    for v in poses.values():
        v.sort(key=lambda a: a[0])
    for v in tel.values():
        v.sort(key=lambda t: t.stamp)
    return maps, poses, tel


def replay(path: str, controller: dict | None = None, lag_s: float = 0.08, tol_deg: float = 5.0,
           peer_charge: float = 100.0) -> list[RobotReplay]:
    """Per robot, how many planner-mode heading commands the replay reproduces. `controller`:
    the batch's overrides (mission.controller_params), e.g. {"planner.geodesic.enabled": False}."""
    from .mission import controller_params
    maps, poses, tel = read_bus(path)
    if not maps:
        raise ValueError(f"{path}: no map recorded on mas/map")
    first = maps[0][1]
    params = controller_params(controller or {}, first.rows, first.cols, first.cell_size)
    map_t = [t for t, _ in maps]
    pose_t = {rid: [t for t, _ in v] for rid, v in poses.items()}
    tol = math.radians(tol_deg)
    out = []
    for rid in sorted(tel):
        rr = RobotReplay(rid)
        planner = ac.PotentialPlanner(params.planner)
        current = None
        for t in tel[rid]:
            if t.mode != bus.MODE_PLANNER or rid not in poses:
                continue
            at = t.stamp - lag_s
            i = bisect.bisect_right(map_t, at) - 1
            own = _latest(pose_t[rid], poses[rid], at)
            if i < 0 or own is None:
                continue
            if i != current:
                m = maps[i][1]
                planner.set_map(m.occupancy, m.visits, m.cell_size, m.origin_x, m.origin_z, m.coverage_count)
                current = i
            own = own[1]
            peers = []
            for j in sorted(poses):
                if j == rid:
                    continue
                p = _latest(pose_t[j], poses[j], at)
                if p is not None:
                    peers.append(ac.Peer(j, ac.Pose2(p[1].x, p[1].z, p[1].heading), peer_charge))
            r = planner.plan(ac.Pose2(own.x, own.z, own.heading), peers)
            ok = abs(math.remainder(r.heading - t.heading_cmd, 2 * math.pi)) < tol
            rr.planner_steps += 1
            rr.matched += ok
            if r.geodesic:
                rr.geodesic_steps += 1
                rr.geodesic_matched += ok
        out.append(rr)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m batch_sim.replay", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", help="a full-stack run folder (with bus.mcap)")
    ap.add_argument("--geodesic", choices=("on", "off"), default="on",
                    help="replay with the geodesic terms and frontier goal on (the default controller) or off")
    ap.add_argument("--lag-s", type=float, default=0.08, help="mission s between a step's inputs and its telemetry")
    ap.add_argument("--tol-deg", type=float, default=5.0)
    a = ap.parse_args(argv)
    path = os.path.join(a.run_dir, "bus.mcap") if os.path.isdir(a.run_dir) else a.run_dir
    ctl = {} if a.geodesic == "on" else {"planner.geodesic.enabled": False}
    for r in replay(path, ctl, a.lag_s, a.tol_deg):
        print(f"robot {r.robot_id}: {r.matched} of {r.planner_steps} planner steps replayed within {a.tol_deg:g} deg "
              f"({100 * r.share:.1f} %); on the geodesic field {r.geodesic_steps}, of them matched {r.geodesic_matched}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
