"""Command line: start a world and print its endpoints; stop cleanly on SIGINT/SIGTERM.

    python -m hil_stub --robots 3 --time-scale 10 --run-dir run/

Output lines (stdout, one per line, then flushed):
    robot <id> <name> <pty device> <run_dir>/robot<id>.tty
    vrpn <host>:<port>            (and `natnet <host>:<command port>` with --natnet-port)
    control <run_dir>/control.sock
    clock <time scale> <origin>   (MAS_TIME_SCALE / MAS_TIME_ORIGIN for the other processes)
    hil_stub ready
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
import time

from mas_protocol.clock import MissionClock

from .stub import Stub
from .world.generator import random_world
from .world.loader import WorldError, default_world, load_world


def parse_fault(spec: str) -> tuple[int, dict]:
    """'2:corrupt_rate=0.01,latency_ms=50' -> (2, {...})"""
    rid, _, rest = spec.partition(":")
    kv = dict(p.split("=", 1) for p in rest.split(",") if p)
    return int(rid), kv


def _raise_priority(step: int = 5) -> None:
    """Nice -5 relative to now where permitted (root or CAP_SYS_NICE); silently kept otherwise."""
    try:
        os.setpriority(os.PRIO_PROCESS, 0, max(-20, os.getpriority(os.PRIO_PROCESS, 0) - step))
    except OSError:
        pass


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hil_stub", description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, help="number of robots (default: those in the world file)")
    ap.add_argument("--world", help="world file (.toml or .json); default: the thesis arena")
    ap.add_argument("--random-world", type=int, metavar="SEED", help="generate a random layout instead")
    ap.add_argument("--time-scale", type=float, help="sim seconds per wall second (default MAS_TIME_SCALE or 1)")
    ap.add_argument("--seed", type=int, default=0, help="noise and placement seed")
    ap.add_argument("--host", default="127.0.0.1", help="address the mocap servers bind")
    ap.add_argument("--vrpn-port", type=int, default=3883, help="VRPN TCP+UDP port (0 = any free port)")
    ap.add_argument("--no-vrpn", action="store_true")
    ap.add_argument("--natnet-port", type=int, help="also serve NatNet 4.1 on this command port")
    ap.add_argument("--natnet-multicast", metavar="GROUP",
                    help="send NatNet frames to this multicast group (default: unicast to connected clients)")
    ap.add_argument("--mocap-rate", type=float, help="mocap rate, sim Hz (default from the world, 100)")
    ap.add_argument("--camera-hfov", type=float, metavar="DEG",
                    help="camera field of view of the full sensor (default from the world, 56; 22 matches the thesis's range fit)")
    ap.add_argument("--run-dir", default="runs/hil_stub", help="where the tty symlinks, control socket and flash dumps go")
    ap.add_argument("--boot-window", type=float, help="bootloader listening time after power-on/reset, sim s (1.1)")
    ap.add_argument("--fault", action="append", default=[], metavar="ID:K=V[,K=V]",
                    help="start-up fault for a robot, e.g. 2:corrupt_rate=0.01,latency_ms=50")
    ap.add_argument("--firmware-lib", help="host-port shared library (default MAS_FIRMWARE_LIB)")
    ap.add_argument("--link-profile", metavar="NAME|FILE",
                    help="link between each robot and the host: bluetooth (the world's default), ideal, or a "
                    "profile file measured on a robot")
    ap.add_argument("--no-priority", action="store_true",
                    help="do not raise the stub's scheduling priority (by default it asks for nice -5 where "
                    "the OS allows: the world stands in for physics and must not trail the mission clock)")
    ap.add_argument("--world-impl", choices=("native", "python"),
                    help="per-step world work: native (default, MAS_HIL_WORLD) or the Python reference models")
    ap.add_argument("--bus", action="store_true", help="publish heartbeats on the Zenoh bus (default endpoint)")
    ap.add_argument("--connect", metavar="ENDPOINT", help="Zenoh endpoint to connect to (implies --bus)")
    ap.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config (implies --bus)")
    ap.add_argument("--bus-prefix", default="mas", help="key prefix on the bus")
    a = ap.parse_args(argv)
    if not a.no_priority:
        _raise_priority()
    try:
        if a.random_world is not None:
            world = random_world(a.random_world, robots=a.robots or 6)
        else:
            world = load_world(a.world) if a.world else default_world()
    except (WorldError, ValueError) as e:
        print(f"hil_stub: {e}", file=sys.stderr)
        return 2
    if a.mocap_rate is not None:
        if not a.mocap_rate > 0:
            print("hil_stub: --mocap-rate must be > 0", file=sys.stderr)
            return 2
        world.mocap.rate_hz = a.mocap_rate
    if a.camera_hfov is not None:
        if not 1.0 <= a.camera_hfov < 180.0:
            print("hil_stub: --camera-hfov must be in [1, 180) degrees", file=sys.stderr)
            return 2
        world.camera.hfov = math.radians(a.camera_hfov)
    clock = MissionClock(scale=a.time_scale)
    stub = Stub(world, robots=a.robots, seed=a.seed, run_dir=a.run_dir, clock=clock,
                vrpn_port=None if a.no_vrpn else a.vrpn_port, natnet_port=a.natnet_port,
                natnet_multicast=a.natnet_multicast, host=a.host,
                boot_window=a.boot_window, firmware_lib=a.firmware_lib, bus=a.bus,
                bus_connect=a.connect, bus_config=a.zenoh_config, bus_prefix=a.bus_prefix,
                world_impl=a.world_impl, link_profile=a.link_profile, log=lambda m: print(m, file=sys.stderr, flush=True))
    try:
        faults = [parse_fault(f) for f in a.fault]
    except ValueError:
        print("hil_stub: --fault expects ID:key=value[,key=value]", file=sys.stderr)
        return 2
    # A plain flag, no lock: a handler that took a threading.Event's lock could interrupt the
    # main thread inside that same lock (a second SIGTERM during stop()) and deadlock it.
    stopping = []
    signal.signal(signal.SIGINT, lambda *_: stopping.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    try:
        stub.start()
        for rid, kv in faults:
            stub.set_faults(rid, **kv)
    except Exception as e:      # firmware missing, port taken, bad fault: one clear line
        print(f"hil_stub: cannot start: {e}", file=sys.stderr)
        stub.stop()
        return 1
    for r in stub.robots:
        print(f"robot {r.id} {r.name} {r.pty.device} {r.pty.link_path}")
    if stub.vrpn:
        print(f"vrpn {stub.vrpn_endpoint()}")
    if stub.natnet:
        print(f"natnet {stub.natnet_endpoint()}")
    print(f"control {stub.control.path}")
    print(f"clock {clock.scale!r} {clock.origin!r}")
    print("hil_stub ready", flush=True)
    while not stopping:
        if stub.error:
            break
        time.sleep(0.2)
    stub.stop()
    return 1 if stub.error else 0


if __name__ == "__main__":
    sys.exit(main())
