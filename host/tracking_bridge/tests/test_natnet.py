"""NatNet client against the HIL stub's NatNetServer: 3.x and 4.x frames over multicast and
unicast, names from the model definitions, a model change, the tracking-valid flag and the
unicast keep-alive."""
from __future__ import annotations

import pytest
from hil_stub.mocap import NatNetServer
from hil_stub.mocap.natnet_server import multicast_loopback_works
from tb_helpers import wait_for

from tracking_bridge.sources.natnet import NatNetSource

VERSIONS = [(3, 0), (3, 1), (4, 0), (4, 1), (4, 2)]
MULTICAST = multicast_loopback_works()


def _run(server, rejects, **kw):
    got = []
    src = NatNetSource("t", rejects, "127.0.0.1", server.command_port, **kw)
    src.start(got.extend)
    assert src.connected.wait(5)
    assert wait_for(lambda: len(src.names) == len(server._bodies))
    return src, got


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("multicast", [True, False])
def test_frames_names_and_valid_flag(version, multicast, rejects):
    if multicast and not MULTICAST:
        pytest.skip("this OS does not deliver multicast on loopback")
    group = "239.255.42.99" if multicast else None
    with NatNetServer(command_port=0, data_port=0, version=version, multicast_group=group) as srv:
        srv.set_bodies([(1, "Rigid Body 1"), (7, "e-puck 7")])
        src, got = _run(srv, rejects)
        try:
            srv.send_frame(41, [(1, (0.1, 0.02, -0.3), (0, 0.6, 0, 0.8), True),
                                (7, (0.5, 0.02, 0.25), (0, 0, 0, 1), False)], timestamp=12.5)
            assert wait_for(lambda: len(got) == 2)
        finally:
            src.stop()
    a, b = got
    assert (a.name, a.body_id, a.valid) == ("Rigid Body 1", 1, True)
    assert a.pos == pytest.approx((0.1, 0.02, -0.3)) and a.quat == pytest.approx((0, 0.6, 0, 0.8))
    assert a.source_time == 12.5
    assert (b.name, b.body_id, b.valid) == ("e-puck 7", 7, False)
    assert src.info.version == version and rejects.total() == 0


def test_model_change_renames_and_adds_bodies(rejects):
    with NatNetServer(command_port=0, data_port=0, version=(4, 1), multicast_group=None) as srv:
        srv.set_bodies([(1, "Rigid Body 1")])
        src, got = _run(srv, rejects)
        try:
            before = src.modeldef_requests
            srv.set_bodies([(1, "e-puck 1"), (2, "e-puck 2")])
            srv.send_frame(1, [(1, (0, 0, 0.1), (0, 0, 0, 1), True)], models_changed=True)
            # within the 3 s silence timeout: the bit alone must trigger the re-request
            assert wait_for(lambda: src.names.get(2) == "e-puck 2", timeout=1.5)
            srv.send_frame(2, [(1, (0, 0, 0.2), (0, 0, 0, 1), True),
                               (2, (0, 0, 0.3), (0, 0, 0, 1), True)])
            assert wait_for(lambda: len(got) == 3)
        finally:
            src.stop()
    assert src.modeldef_requests > before
    assert [(p.name, p.body_id) for p in got] == [("Rigid Body 1", 1), ("e-puck 1", 1), ("e-puck 2", 2)]


def test_unicast_keepalive_keeps_the_subscription(rejects):
    with NatNetServer(command_port=0, data_port=0, version=(3, 1), multicast_group=None,
                      client_timeout=0.8) as srv:
        srv.set_bodies([(3, "Robot")])
        src, got = _run(srv, rejects, keepalive=0.1)
        try:
            for k in range(12):  # 1.2 s: 1.5 times the server's client timeout
                srv.send_frame(k, [(3, (0, 0, 0), (0, 0, 0, 1), True)])
                wait_for(lambda: False, timeout=0.1)
            assert wait_for(lambda: len(got) == 12)
        finally:
            src.stop()
    assert srv.keepalives >= 8


def test_frame_times_count_from_the_server_start_and_give_the_system_latency(rejects):
    """Motive's frame time is seconds since it started, not epoch; Transmit - CameraMidExposure
    (hi-res ticks) is the latency inside the mocap system, which the source keeps."""
    now = [1.7e9]
    with NatNetServer(command_port=0, data_port=0, version=(4, 1), multicast_group=None,
                      clock=lambda: now[0]) as srv:
        srv.set_bodies([(1, "A")])
        src, got = _run(srv, rejects)
        try:
            now[0] += 2.5
            srv.send_frame(1, [(1, (0, 0, 0), (0, 0, 0, 1), True)])        # sent now: 2.5 s up
            assert wait_for(lambda: len(got) == 1)
            first = src.latency
            srv.send_frame(2, [(1, (0, 0, 0), (0, 0, 0, 1), True)], timestamp=3.0, transmit=3.125)
            assert wait_for(lambda: len(got) == 2)
        finally:
            src.stop()
    assert [p.source_time for p in got] == [2.5, 3.0]
    assert 0 < first < 0.001                              # the server's own processing time
    assert src.latency == pytest.approx(0.125, abs=1e-6)
