"""VRPN client against the HIL stub's VrpnServer: several trackers on one connection, TCP-only
and UDP delivery, minor-version tolerance, trackers described mid-stream."""
from __future__ import annotations

import threading

import pytest
from tb_helpers import wait_for
from hil_stub.mocap import VrpnServer

from tracking_bridge.sources.vrpn import VrpnSource

BODIES = {"Rigid Body 1": (0.1, 0.02, -0.3), "e-puck 2": (-0.2, 0.02, 0.4), "Tracker0": (0, 0, 0.5)}


def _stream(server, rounds=20):
    for k in range(rounds):
        server.report_many([(n, (p[0], p[1], p[2] + k * 1e-3), (0, 0.6, 0, 0.8), 1000.0 + k, 0)
                            for n, p in BODIES.items()])


@pytest.mark.parametrize("transport", ["tcp", "udp"])
def test_several_trackers_on_one_connection(transport, rejects):
    # Velocity reports ride along (another type on the same senders) and must be ignored.
    with VrpnServer(port=0, version="07.35", send_velocity=True) as server:
        for n in BODIES:
            server.add_tracker(n)
        got = []
        src = VrpnSource("t", rejects, "127.0.0.1", server.port, names=None, transport=transport)
        src.start(got.extend)
        try:
            assert src.connected.wait(5)
            assert wait_for(lambda: server.client_count == 1)
            if transport == "udp":  # the UDP description follows the cookie
                assert wait_for(lambda: server.udp_client_count == 1)
            else:
                assert server.udp_client_count == 0
            assert src.server_version == "07.35"  # another minor version is accepted
            _stream(server)  # a burst: reports of one body read together collapse to the newest
            assert wait_for(lambda: len(got) + src.superseded == 60)
            assert len(got) >= 3
        finally:
            src.stop()
    assert rejects.total() == 0
    last = {p.name: p for p in got}
    assert set(last) == set(BODIES)  # "VRPN Control" is never a body
    p = last["e-puck 2"]
    assert p.pos == pytest.approx((-0.2, 0.02, 0.4 + 19e-3))
    assert p.quat == pytest.approx((0, 0.6, 0, 0.8))
    assert p.source_time == pytest.approx(1019.0)
    assert p.valid and p.body_id is None


def test_name_filter_and_tracker_added_mid_stream(rejects):
    with VrpnServer(port=0) as server:
        server.add_tracker("A")
        got = []
        src = VrpnSource("t", rejects, "127.0.0.1", server.port, names={"A", "Late body"})
        src.start(got.extend)
        try:
            assert src.connected.wait(5) and wait_for(lambda: server.client_count == 1)
            server.add_tracker("Unwanted")
            server.add_tracker("Late body")  # described to the connected client right away
            server.report_many([("A", (1, 0, 0), (0, 0, 0, 1), None, 0),
                                ("Unwanted", (2, 0, 0), (0, 0, 0, 1), None, 0),
                                ("Late body", (3, 0, 0), (0, 0, 0, 1), None, 0),
                                ("Late body", (4, 0, 0), (0, 0, 0, 1), None, 1)])
            assert wait_for(lambda: len(got) >= 3)
        finally:
            src.stop()
    assert [(p.name, p.pos[0]) for p in got] == [("A", 1), ("Late body", 3), ("Late body/1", 4)]


def test_backlog_is_skipped_not_queued(rejects):
    """A bridge that fell behind delivers the newest pose of each body, not the whole queue."""
    with VrpnServer(port=0) as server:
        server.add_tracker("A")
        got = []
        src = VrpnSource("t", rejects, "127.0.0.1", server.port)
        hold = threading.Event()

        def slow_sink(batch):
            got.extend(batch)
            if len(got) == 1:
                hold.wait(2)

        src.start(slow_sink)
        try:
            assert wait_for(lambda: server.client_count == 1)
            server.report("A", (0.0, 0, 0), (0, 0, 0, 1))
            assert wait_for(lambda: len(got) == 1)  # the sink is now busy
            for k in range(1, 101):
                server.report("A", (float(k), 0, 0), (0, 0, 0, 1))
            hold.set()
            assert wait_for(lambda: got[-1].pos[0] == 100.0)
        finally:
            src.stop()
    assert len(got) < 10 and len(got) + src.superseded == 101
