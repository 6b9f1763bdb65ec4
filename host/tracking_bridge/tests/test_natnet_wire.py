"""NatNet parser on malformed input: truncated packets and sections, impossible counts and
unknown versions are ParseErrors with a reason; the client counts them and keeps streaming."""
from __future__ import annotations

import socket
import struct

import pytest
from hil_stub.mocap import NatNetServer
from tb_helpers import wait_for

from tracking_bridge.sources import natnet_wire as nw
from tracking_bridge.sources.natnet import NatNetSource


def _frame_bytes(version):
    srv = NatNetServer(version=version, multicast_group=None)
    srv.set_bodies([(1, "A"), (2, "B")])
    return srv._frame_payload(5, [(1, (1, 2, 3), (0, 0, 0, 1), True),
                                  (2, (4, 5, 6), (0, 0, 0, 1), False)], True, 1.5)


@pytest.mark.parametrize("version", [(3, 0), (4, 0), (4, 1)])
def test_every_truncation_is_a_parse_error(version):
    data = _frame_bytes(version)
    fr = nw.parse_frame(data, version)
    assert fr.frame_no == 5 and fr.models_changed and len(fr.bodies) == 2
    for cut in range(0, len(data) - 6, 7):
        with pytest.raises(nw.ParseError) as e:
            nw.parse_frame(data[:cut], version)
        assert e.value.reason in ("truncated", "bad_count")


def test_impossible_counts_and_versions():
    data = bytearray(_frame_bytes((3, 1)))
    struct.pack_into("<i", data, 4, 10_000_000)  # marker-set count
    with pytest.raises(nw.ParseError, match="bad_count"):
        nw.parse_frame(bytes(data), (3, 1))
    with pytest.raises(nw.ParseError, match="unsupported_version"):
        nw.parse_frame(_frame_bytes((3, 1)), (2, 9))
    with pytest.raises(nw.ParseError, match="truncated"):
        nw.split_packet(struct.pack("<HH", 7, 100) + b"\0" * 10)
    with pytest.raises(nw.ParseError, match="truncated"):
        nw.parse_modeldef(struct.pack("<ii", 3, 1) + b"name-without-end", (4, 0))


def test_client_survives_garbage_on_its_sockets(rejects):
    with NatNetServer(command_port=0, data_port=0, version=(4, 1), multicast_group=None) as srv:
        srv.set_bodies([(1, "A")])
        got = []
        src = NatNetSource("t", rejects, "127.0.0.1", srv.command_port)
        src.start(got.extend)
        try:
            assert src.connected.wait(5) and wait_for(lambda: srv.clients and src.names)
            addr = srv.clients[0]
            good = nw.packet(nw.NAT_FRAMEOFDATA, _frame_bytes((4, 1)))
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as g:
                for junk in (b"\x07", good[:30], nw.packet(nw.NAT_FRAMEOFDATA, b"\xff" * 40),
                             nw.packet(nw.NAT_MODELDEF, b"\x05\0\0\0\x01"), b"\x63\0\xff\xff"):
                    g.sendto(junk, addr)
            srv.send_frame(9, [(1, (0.5, 0, 0), (0, 0, 0, 1), True)])
            assert wait_for(lambda: got and got[-1].pos[0] == 0.5)
        finally:
            src.stop()
    assert rejects.total() >= 4 and src.connects == 1
