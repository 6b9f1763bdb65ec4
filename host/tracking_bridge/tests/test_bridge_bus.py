"""The bridge in-process on a real Zenoh session: VrpnServer -> Bridge -> subscriber. Poses in
the arena frame with source and receive times, a body that drops out goes stale on
`<p>/tracking/<id>`, a zeroed pose is dropped, counted and published as not tracking-valid."""
from __future__ import annotations

import math
import threading
import time

import pytest
from hil_stub.mocap import VrpnServer
from mas_protocol import bus, zsession
from mas_protocol.clock import MissionClock
from tb_helpers import wait_for

from tracking_bridge.bridge import Bridge
from tracking_bridge.config import BridgeConfig


def hil_pose(x, z, phi, w=120.0, l=240.0):  # the HIL stub's Motive-like mapping (frames.md)
    return ((x - w / 2) / 100, 0.02, -(z - l / 2) / 100), (0.0, math.sin(phi / 2), 0.0, math.cos(phi / 2))


class Inbox:
    def __init__(self, session, key):
        self.items, self.lock = [], threading.Lock()
        self.sub = session.declare_subscriber(key, self._on)

    def _on(self, sample):
        msg = bus.decode(bytes(sample.payload.to_bytes()))
        with self.lock:
            self.items.append(msg)

    def of(self, robot):
        with self.lock:
            return [m for m in self.items if m.robot_id == robot]


@pytest.fixture
def rendezvous(endpoint):
    s = zsession.open_rendezvous(endpoint)
    yield s
    s.close()


def test_poses_status_and_dropout(endpoint, rendezvous):
    poses, status = Inbox(rendezvous, "t1/pose/*"), Inbox(rendezvous, "t1/tracking/*")
    beats = Inbox(rendezvous, "t1/heartbeat/bridge/0")
    with VrpnServer(port=0) as server:
        cfg = BridgeConfig(sources=[f"vrpn://e-puck 1,e-puck 2@127.0.0.1:{server.port}"],
                           bodies={"e-puck 1": 1, "e-puck 2": 2}, prefix="t1",
                           frame={"preset": "sim"}, stale_after_s=0.3, publish_hz=10.0)
        session = zsession.open_client(endpoint)
        bridge = Bridge(cfg, session, clock=MissionClock(scale=1.0, origin=0.0)).start()
        try:
            assert wait_for(lambda: server.client_count == 1)
            t0 = time.time()
            for k in range(30):  # 100 Hz, both bodies
                items = [("e-puck 1", *hil_pose(30 + k, 50, 0.5), 500.0 + k / 100, 0),
                         ("e-puck 2", *hil_pose(90, 200, -2.0), 500.0 + k / 100, 0)]
                server.report_many(items)
                time.sleep(0.01)
            assert wait_for(lambda: len(poses.of(1)) == 30 and len(poses.of(2)) == 30)
            for k in range(40):  # e-puck 2 drops out
                server.report("e-puck 1", *hil_pose(60, 50, 0.5))
                time.sleep(0.01)
            assert wait_for(lambda: any(s.state == bus.TRACK_STALE for s in status.of(2)))
            server.report("e-puck 1", (0.0, 0.0, 0.0), (0, 0, 0, 1))  # "zero when untracked"
            assert wait_for(lambda: not poses.of(1)[-1].tracking_valid)
            assert wait_for(lambda: beats.of(bus.NO_ROBOT), timeout=2)
        finally:
            bridge.stop()
            session.close()
    p = poses.of(1)[29]
    assert (p.x, p.z, p.heading) == pytest.approx((59, 50, 0.5), abs=1e-4)
    assert p.source_time == pytest.approx(500.29) and p.tracking_valid
    assert p.stamp == pytest.approx(t0, abs=2.0)                 # mission clock = wall clock here
    assert [q.seq for q in poses.of(1)[:30]] == list(range(30))
    q = poses.of(2)[0]
    assert (q.x, q.z, q.heading) == pytest.approx((90, 200, -2.0), abs=1e-4)
    stale = [q for q in poses.of(2) if not q.tracking_valid]     # lost body: last values, not valid
    assert stale and (stale[0].x, stale[0].z) == pytest.approx((90, 200), abs=1e-4)
    last = poses.of(1)[-1]
    assert (last.x, last.z) == pytest.approx((60, 50), abs=1e-4)  # held, not (60, 120)
    ok = [s for s in status.of(1) if s.state == bus.TRACK_OK]
    assert ok and max(s.rate_hz for s in ok) >= 50
    assert bridge.rejects.counts["all_zero"] == 1 and bridge.health[1].rejected == 1
    hb = beats.of(bus.NO_ROBOT)[-1]
    assert (hb.role, hb.state) == (bus.ROLE_BRIDGE, bus.STATE_RUNNING)
    # Every header carries this bridge's epoch (a restarted bridge is new to its receivers).
    assert {m.epoch for m in poses.items + status.items + beats.items} == {bridge.epoch}


def test_natnet_bodies_by_name_and_id_with_untracked_status(endpoint, rendezvous):
    from hil_stub.mocap import NatNetServer
    poses, status = Inbox(rendezvous, "t2/pose/*"), Inbox(rendezvous, "t2/tracking/*")
    with NatNetServer(command_port=0, data_port=0, version=(3, 1), multicast_group=None) as srv:
        srv.set_bodies([(1, "Rigid Body 1"), (9, "unnamed in config")])
        cfg = BridgeConfig(sources=[f"natnet://127.0.0.1:{srv.command_port}"],
                           bodies={"Rigid Body 1": 4, "id:9": 5}, prefix="t2",
                           frame={"preset": "sim"}, stale_after_s=0.5, publish_hz=10.0)
        session = zsession.open_client(endpoint)
        bridge = Bridge(cfg, session).start()
        try:
            assert wait_for(lambda: bridge.sources[0].names)
            for k in range(20):
                pos9, q9 = hil_pose(10, 20, 1.0)
                srv.send_frame(k, [(1, *hil_pose(100, 230, 3.0), True), (9, pos9, q9, k < 10)])
                time.sleep(0.01)
            assert wait_for(lambda: len(poses.of(4)) == 20 and len(poses.of(5)) == 20)
            assert wait_for(lambda: any(s.state == bus.TRACK_UNTRACKED for s in status.of(5)))
        finally:
            bridge.stop()
            session.close()
    a = poses.of(4)[-1]
    assert (a.x, a.z, a.heading, a.tracking_valid) == pytest.approx((100, 230, 3.0, True), abs=1e-4)
    b = poses.of(5)
    assert all(p.tracking_valid for p in b[:10]) and not any(p.tracking_valid for p in b[10:])
    assert (b[-1].x, b[-1].z) == pytest.approx((10, 20), abs=1e-4)  # last valid values held
    assert bridge.health[5].rejected == 10 and bridge.rejects.counts["untracked"] == 10


def test_pose_beyond_the_layout_is_counted_and_the_stream_goes_on(endpoint, rendezvous):
    """A finite position the float32 field cannot hold (1e37 m) is rejected as unencodable;
    the source keeps its connection and the next pose is published."""
    poses = Inbox(rendezvous, "t3/pose/*")
    with VrpnServer(port=0) as server:
        cfg = BridgeConfig(sources=[f"vrpn://A@127.0.0.1:{server.port}"], bodies={"A": 1},
                           prefix="t3", frame={"preset": "sim"})
        session = zsession.open_client(endpoint)
        bridge = Bridge(cfg, session).start()
        try:
            assert wait_for(lambda: server.client_count == 1)
            server.report("A", *hil_pose(10, 20, 0.0))
            assert wait_for(lambda: len(poses.of(1)) == 1)
            server.report("A", (1e37, 0.0, 0.0), (0, 0, 0, 1))
            assert wait_for(lambda: bridge.rejects.counts["unencodable"] == 1)
            server.report("A", *hil_pose(30, 40, 0.0))
            assert wait_for(lambda: len(poses.of(1)) == 2)
        finally:
            bridge.stop()
            session.close()
    assert bridge.sources[0].connects == 1
    assert (poses.of(1)[-1].x, poses.of(1)[-1].z) == pytest.approx((30, 40), abs=1e-4)
