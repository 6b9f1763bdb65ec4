"""Benchmark (prints figures, not a test): N bodies at R Hz through VRPN (TCP, UDP) and NatNet
(multicast, unicast) into the bridge and out on a real Zenoh session; sustained rate and the
bridge's added latency (socket receive -> Zenoh put returned), median and p99.

    python host/tracking_bridge/bench/bench_throughput.py [--bodies 20] [--rate 360] [--seconds 5]
"""
from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import socket
import statistics
import sys
import time
from pathlib import Path

_repo = Path(__file__).resolve().parents[3]
for _p in (_repo / "host" / "tracking_bridge", _repo / "protocol" / "python", _repo / "sim" / "hil_stub"):
    sys.path.insert(0, str(_p))

from hil_stub.mocap import NatNetServer, VrpnServer  # noqa: E402
from hil_stub.mocap.natnet_server import multicast_loopback_works  # noqa: E402
from mas_protocol import zsession  # noqa: E402

from tracking_bridge.bridge import Bridge  # noqa: E402
from tracking_bridge.config import BridgeConfig  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def body_pose(i: int, t: float):
    a = 0.5 * t + i
    return ((0.4 * math.cos(a), 0.02, 0.8 * math.sin(a)), (0.0, math.sin(a / 2), 0.0, math.cos(a / 2)))


def feeder(send, rate: float, seconds: float) -> int:
    """Calls send(t) at `rate` Hz on absolute deadlines; returns the ticks sent."""
    start = time.monotonic()
    ticks = 0
    while True:
        due = start + ticks / rate
        if due - start >= seconds:
            return ticks
        wait = due - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        send(time.monotonic() - start)
        ticks += 1


def mocap_process(kind: str, bodies: int, rate: float, conn) -> None:
    """The mocap system, in its own process as in the lab (another machine there)."""
    names = [f"e-puck {i}" for i in range(bodies)]
    if kind.startswith("vrpn"):
        server = VrpnServer(port=0).start()
        for n in names:
            server.add_tracker(n)
        conn.send(f"vrpn://{','.join(names)}@127.0.0.1:{server.port}?transport={kind.split('-')[1]}")

        def send(t):
            server.report_many([(n, *body_pose(i, t), None, 0) for i, n in enumerate(names)])
    else:
        group = "239.255.42.99" if kind == "natnet-multicast" else None
        server = NatNetServer(command_port=0, data_port=0, version=(4, 1), multicast_group=group).start()
        server.set_bodies([(i + 1, n) for i, n in enumerate(names)])
        conn.send(f"natnet://127.0.0.1:{server.command_port}")
        frame = [0]

        def send(t):
            frame[0] += 1
            server.send_frame(frame[0], [(i + 1, *body_pose(i, t), True) for i in range(bodies)])
    while True:
        cmd = conn.recv()
        if cmd is None:
            break
        conn.send(feeder(send, rate, cmd))
    server.stop()


def bus_process(endpoint: str, conn) -> None:
    """The consumers of the poses (agents), in their own process: counts what arrives."""
    from mas_protocol import bus
    session = zsession.open_rendezvous(endpoint)
    delays: list[float] = []

    def on_pose(sample):
        now = time.time()  # the bridge's stamp is the mission clock = wall clock here
        delays.append(now - bus.decode(bytes(sample.payload.to_bytes())).stamp)

    sub = session.declare_subscriber("bench/pose/*", on_pose)
    conn.send("ready")
    while conn.recv() is not None:
        got = sorted(delays)
        delays.clear()
        conn.send((len(got), got[len(got) // 2] if got else math.nan,
                   got[int(0.99 * (len(got) - 1))] if got else math.nan))
    sub.undeclare()
    session.close()


def run(kind: str, bodies: int, rate: float, seconds: float) -> dict:
    ctx = mp.get_context("spawn")
    mocap_end, mocap_conn = ctx.Pipe()
    bus_end, bus_conn = ctx.Pipe()
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    procs = [ctx.Process(target=mocap_process, args=(kind, bodies, rate, mocap_conn)),
             ctx.Process(target=bus_process, args=(endpoint, bus_conn))]
    for p in procs:
        p.start()
    url = mocap_end.recv()
    bus_end.recv()
    session = zsession.open_client(endpoint)
    names = [f"e-puck {i}" for i in range(bodies)]
    cfg = BridgeConfig(sources=[url], bodies={n: i for i, n in enumerate(names)}, prefix="bench",
                       frame={"preset": "sim"}).validate()
    bridge = Bridge(cfg, session).start()
    try:
        bridge.sources[0].connected.wait(5)
        time.sleep(0.5)  # descriptions / model definitions settle
        mocap_end.send(0.5)  # warm-up
        mocap_end.recv()
        time.sleep(0.2)
        bridge.latency.clear()
        bus_end.send("count")
        bus_end.recv()
        pub0 = bridge.published
        cpu0 = time.process_time()
        t0 = time.monotonic()
        mocap_end.send(seconds)
        ticks = mocap_end.recv()
        elapsed = time.monotonic() - t0
        time.sleep(0.2)
        bus_end.send("count")
        pub = bridge.published - pub0
        rec, e2e50, e2e99 = bus_end.recv()
        cpu = time.process_time() - cpu0
        lat = sorted(bridge.latency)
    finally:
        bridge.stop()
        session.close()
        mocap_end.send(None)
        bus_end.send(None)
        for p in procs:
            p.join(timeout=5)
    return {"kind": kind, "sent": ticks * bodies, "published": pub, "received": rec,
            "rate_hz": pub / bodies / elapsed, "sent_hz": ticks / elapsed,
            "cpu_us": 1e6 * cpu / pub if pub else math.nan,
            "p50_us": 1e6 * statistics.median(lat) if lat else math.nan,
            "p99_us": 1e6 * lat[int(0.99 * (len(lat) - 1))] if lat else math.nan,
            "max_us": 1e6 * lat[-1] if lat else math.nan,
            "e2e50_us": 1e6 * e2e50, "e2e99_us": 1e6 * e2e99}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bodies", type=int, default=20)
    ap.add_argument("--rate", type=float, default=360.0)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--only", action="append", metavar="SOURCE",
                    help="vrpn-tcp, vrpn-udp, natnet-unicast or natnet-multicast (repeatable)")
    a = ap.parse_args()
    kinds = ["vrpn-tcp", "vrpn-udp", "natnet-unicast"]
    if multicast_loopback_works():
        kinds.append("natnet-multicast")
    if a.only:
        kinds = [k for k in kinds if k in a.only]
    print(f"{a.bodies} bodies at {a.rate:g} Hz for {a.seconds:g} s per source "
          f"(bridge added latency = socket receive -> Zenoh put returned)")
    print(f"{'source':18} {'sent':>7} {'published':>9} {'on bus':>7} {'sender Hz':>9} "
          f"{'per-body Hz':>11} {'p50 us':>7} {'p99 us':>7} {'max us':>8} {'CPU us/pose':>11} "
          f"{'bus p50':>7} {'bus p99':>7} {'load':>5}")
    for kind in kinds:
        r = run(kind, a.bodies, a.rate, a.seconds)
        print(f"{r['kind']:18} {r['sent']:7d} {r['published']:9d} {r['received']:7d} "
              f"{r['sent_hz']:9.1f} {r['rate_hz']:11.1f} {r['p50_us']:7.0f} {r['p99_us']:7.0f} "
              f"{r['max_us']:8.0f} {r['cpu_us']:11.1f} {r['e2e50_us']:7.0f} {r['e2e99_us']:7.0f} "
              f"{os.getloadavg()[0]:5.1f}")
    print("sender Hz: rate the mocap process achieved; CPU us/pose: bridge process CPU time (all its\n"
          "threads, Zenoh's included) per published pose; bus p50/p99: socket receive in the bridge\n"
          "-> sample delivered to a subscriber in another process (us); load: 1-min load average")


if __name__ == "__main__":
    main()
