"""Run lifecycle over a real Zenoh session: start on the first pose, the complete event published
once and served by <p>/event/last to a late joiner, the server heartbeat, and events from the
tool recorded in the event log."""
import json

from mas_protocol import bus

from state_server import config
from zbus import Client, wait_for


def test_complete_event_and_event_last(live_server, endpoint):
    cfg = config.from_dict({"arena": {"width_cm": 20.0, "length_cm": 20.0},
                            "coverage": {"completion": 0.3}, "records": {"report_final": False}})
    srv = live_server(cfg=cfg, robots={1}).server
    c = Client(endpoint)
    events, beats = [], []
    subs = [c.s.declare_subscriber("mas/event", lambda s: events.append(bus.decode(s.payload.to_bytes()))),
            c.s.declare_subscriber("mas/heartbeat/server/0", lambda s: beats.append(s))]
    try:
        # A heartbeat received means the subscriptions reached the server: no event is missed.
        assert wait_for(lambda: beats, timeout=3)
        c.pose(1, 10.0, 10.0)
        assert wait_for(lambda: len(events) >= 2, timeout=5)
        assert [e.event for e in events[:2]] == [bus.EVENT_START, bus.EVENT_COMPLETE]
        assert 0.8 <= events[1].mission_time < 2.0 and events[1].explored_fraction > 0.3
        late = Client(endpoint)
        assert late.get_event().event == bus.EVENT_COMPLETE
        late.close()
        assert bus.decode(beats[0].payload.to_bytes(), "heartbeat").role == bus.ROLE_SERVER
        c.put("mas/event", bus.Event(2, 1, 0.0, 5.0, 0.4, bus.EVENT_ROBOT_DROPPED, "robot 2 lost").encode())
        log = srv.records.dir / "events.jsonl"
        assert wait_for(lambda: "robot 2 lost" in log.read_text())
        rows = [json.loads(line) for line in log.read_text().splitlines()]
        assert [(r["source"], r["event"]) for r in rows] == [
            ("server", bus.EVENT_START), ("server", bus.EVENT_COMPLETE), ("bus", bus.EVENT_ROBOT_DROPPED)]
    finally:
        for s in subs:
            s.undeclare()
        c.close()
