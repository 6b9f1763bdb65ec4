"""The state server answers clock-offset queries on <p>/clock/server/0 (protocol/bus.md, "Clock
offset") with its mission clock; a malformed request is counted and gets no reply."""
import time

from mas_protocol import clock_offset

from zbus import Client, wait_for


def test_server_answers_clock_queries_with_its_mission_clock(live_server, endpoint):
    srv = live_server().server
    c = Client(endpoint)
    try:
        behind = lambda: time.time() - 3.0          # this "host" runs 3 s behind the server
        r = None
        assert wait_for(lambda: (r := clock_offset.measure_offset(c.s, "mas", count=4, clock=behind)).ok)
        r = clock_offset.measure_offset(c.s, "mas", count=8, clock=behind)
        assert r.ok and abs(r.offset - 3.0) <= r.uncertainty + 0.005, r
        assert list(c.s.get(clock_offset.key_clock("mas"), payload=b"C\x01\xff\xff", timeout=0.5)) == []
        assert wait_for(lambda: srv.rejects.snapshot().get("bad_size", 0) >= 1)
    finally:
        c.close()
