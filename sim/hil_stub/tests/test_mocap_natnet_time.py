"""NatNet times as Motive sends them: seconds since the server started, hi-res ticks on the same
clock (echo replies too), and end to end, HIL NatNet server -> tracking bridge -> bus.Pose: the
source time counts from the server's start, the pose's stamp is the mission clock at receipt,
and the frame's timing fields put the exposure back on the mission clock."""
import socket
import struct
import sys
import threading
from pathlib import Path

import pytest

from mas_protocol.clock import MissionClock

from hil_stub.mocap import NatNetServer
from hil_stub.mocap.natnet_server import CLOCK_HZ, NAT_ECHOREQUEST, NAT_ECHORESPONSE, packet
from hil_stub.tracking.sinks import AsyncSink, NatNetSink
from mocap_helpers import wait, wire

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "host" / "tracking_bridge"))
from tracking_bridge.sources import natnet_wire as nw  # noqa: E402


def test_echo_replies_carry_the_server_ticks_since_start():
    now = [1.7e9]
    with NatNetServer(command_port=0, data_port=0, multicast_group=None, clock=lambda: now[0]) as srv:
        now[0] += 12.25
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.settimeout(2.0)
            s.sendto(packet(NAT_ECHOREQUEST, struct.pack("<Q", 77)), ("127.0.0.1", srv.command_port))
            msg, n = struct.unpack_from("<HH", reply := s.recv(1024))
    assert msg == NAT_ECHORESPONSE and n == 16
    assert struct.unpack_from("<QQ", reply, 4) == (77, int(12.25 * CLOCK_HZ))


def test_sink_puts_the_server_on_the_mission_clock(make_stub):
    """Frames from the world: their times are mission seconds since the server started, and the
    server's uptime (echo, defaults) runs on the same clock."""
    clock = MissionClock(scale=2.0)
    with NatNetServer(command_port=0, data_port=0, multicast_group=None) as srv:
        sink = AsyncSink(NatNetSink(srv, clock=clock))    # as Stub.start: server, sink, world
        start = clock.now() - srv.uptime()
        st = make_stub(robots=2, clock=clock)
        wire(st, sink)
        cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        cmd.settimeout(2.0)
        cmd.sendto(nw.packet(0, nw.connect_payload((4, 1))), ("127.0.0.1", srv.command_port))
        frames = []
        try:
            while len(frames) < 100:
                msg, payload = nw.split_packet(cmd.recv(65536))
                if msg == 7:
                    frames.append((nw.parse_frame(payload, (4, 1)), st.clock.now()))
        finally:
            cmd.close()
            sink.stop()
    for fr, recv in frames:
        assert 0.0 <= fr.timestamp and start + fr.timestamp <= recv      # never in the future
        assert abs(fr.mid_exposure - fr.timestamp * CLOCK_HZ) <= 1
        assert fr.mid_exposure <= fr.data_received <= fr.transmit
    steps = [b[0].timestamp - a[0].timestamp for a, b in zip(frames, frames[1:])]
    assert sorted(steps)[len(steps) // 2] == pytest.approx(0.01, abs=2e-6)   # 100 Hz, mission time


def test_hil_natnet_to_bridge_to_bus_keeps_the_times_apart_and_right(make_stub):
    """With 100 ms of mocap latency in the world: the bridge's NatNet source reads that latency
    from the frames' timing fields, the pose's stamp is its receipt on the mission clock, and
    server start + source time + latency lands on the stamp."""
    from hil_stub.world.loader import default_world
    from mas_protocol import bus, zsession
    from tracking_bridge.bridge import Bridge
    from tracking_bridge.config import BridgeConfig

    w = default_world()
    w.mocap.latency_ms = 100.0
    clock = MissionClock(scale=1.0)
    srv = NatNetServer(command_port=0, data_port=0, multicast_group=None).start()
    sink = AsyncSink(NatNetSink(srv, clock=clock))        # as Stub.start: server, sink, world
    start = clock.now() - srv.uptime()
    st = make_stub(world=w, robots=2, clock=clock)
    wire(st, sink)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{probe.getsockname()[1]}"
    rendezvous = zsession.open_rendezvous(endpoint)
    got, lock = [], threading.Lock()

    def on_pose(sample):
        msg = bus.decode(bytes(sample.payload.to_bytes()), expect="pose")
        with lock:
            got.append((msg, st.clock.now()))

    sub = rendezvous.declare_subscriber("nt/pose/1", on_pose)
    session = zsession.open_client(endpoint)
    cfg = BridgeConfig(sources=[f"natnet://127.0.0.1:{srv.command_port}"],
                       bodies={"epuck1": 1, "epuck2": 2}, prefix="nt",
                       frame={"preset": "sim", "arena_cm": [w.arena.width, w.arena.length]})
    bridge = Bridge(cfg, session, clock=st.clock).start()
    try:
        assert wait(lambda: len(got) >= 60, 20.0)
        latency = bridge.sources[0].latency
    finally:
        bridge.stop()
        session.close()
        sub.undeclare()
        rendezvous.close()
        sink.stop()
        srv.stop()
    with lock:
        poses = list(got)
    dt = w.physics.dt   # the world flushes a frame on a step, up to one dt before the clock
    for p, delivered in poses:
        assert p.tracking_valid
        assert 0.0 < p.source_time < delivered - start                  # seconds since start
        exposure = start + p.source_time                                # on the mission clock
        assert exposure + 0.1 - dt <= p.stamp <= delivered              # held 100 ms, then read
    # Transmit - CameraMidExposure: the 100 ms, plus the HIL's own send delay under load
    assert 0.1 - dt <= latency <= max(p.stamp - (start + p.source_time) for p, _d in poses) + 1e-3
    r = st.robot(1).body
    assert (poses[-1][0].x, poses[-1][0].z) == pytest.approx((r.x, r.z), abs=0.5)

