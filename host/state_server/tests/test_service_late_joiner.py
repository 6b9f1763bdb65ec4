"""Late joiner over a real Zenoh session: a client that connects after the updates gets the
current map at once from <p>/map/current, and the start event from <p>/event/last."""
import numpy as np
from mas_protocol import bus

from zbus import Client, wait_for


def test_late_joiner_gets_the_current_map(live_server, endpoint):
    srv = live_server(robots={1, 2}).server
    early = Client(endpoint)
    try:
        early.pose(1, 60.5, 120.5)
        early.obs(2, (30.5, 40.5), (30.5, 41.5))
        assert wait_for(lambda: srv.engine.step_count >= 3 and srv.engine.grid.p[30, 40] > 0.55)
    finally:
        early.close()
    late = Client(endpoint)
    try:
        m = late.get_map()
        assert (m.rows, m.cols, m.cell_size) == (120, 240, 1.0)
        occ = bus.dequantise(m.occupancy)
        assert occ[60, 120] < 0.5 and occ[30, 40] > 0.55       # footprint and hit are there
        assert occ[0, 0] == np.float32(127 / 254)               # untouched cell is unknown
        assert m.visits is not None and m.visits[60, 120] >= 3
        assert m.step >= 3
        ev = late.get_event()
        assert ev.event == bus.EVENT_START and "robot 1" in ev.reason
        assert late.get_map(planes=0).visits is None             # a request without visits
    finally:
        late.close()


def test_map_is_published_periodically(live_server, endpoint):
    live_server()
    c = Client(endpoint)
    got = []
    sub = c.s.declare_subscriber("mas/map", lambda s: got.append(bus.decode(s.payload.to_bytes(), "map")))
    try:
        assert wait_for(lambda: len(got) >= 3, timeout=3)
        seqs = [m.seq for m in got]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    finally:
        sub.undeclare()
        c.close()
