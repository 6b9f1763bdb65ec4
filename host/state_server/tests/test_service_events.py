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


def test_agent_events_on_their_own_key_are_logged_and_checked(live_server, endpoint):
    """An agent host's escape and camera-off events travel on <p>/event/agent/<id> (the secure
    bus lets robot N publish only its own key there) and reach events.jsonl. One whose robot_id
    is not the key's, or a run event (an abort) on an agent's key, is rejected and counted; an
    escape on the run key from an older agent host is still logged, and counted."""
    s = live_server(robots={1, 2})
    srv = s.server
    c = Client(endpoint)
    log = srv.records.dir / "events.jsonl"
    try:
        esc = "escape 1 wall_follow (wall on the right) at (20.5, 130.0) cm: stuck, no_new_cells"
        cam = "camera off: the firmware streams no camera frames"
        c.put(bus.key_event_agent("mas", 1), bus.Event(1, 0, 3.0, 2.0, 0.1, bus.EVENT_ESCAPE, esc).encode())
        c.put(bus.key_event_agent("mas", 2), bus.Event(2, 0, 3.5, 2.5, 0.1, bus.EVENT_CAMERA_OFF, cam).encode())
        c.put(bus.key_event_agent("mas", 1), bus.Event(2, 1, 4.0, 3.0, 0.1, bus.EVENT_ESCAPE, "robot 2 as 1").encode())
        c.put(bus.key_event_agent("mas", 2), bus.Event(2, 2, 4.0, 3.0, 0.1, bus.EVENT_ABORT, "forged abort").encode())
        c.put(bus.key_event_agent("mas", 7), bus.Event(7, 0, 4.0, 3.0, 0.1, bus.EVENT_ESCAPE, "robot 7").encode())
        c.put(bus.key_event("mas"), bus.Event(1, 1, 5.0, 4.0, 0.1, bus.EVENT_ESCAPE, "old agent host").encode())
        # Zenoh orders samples per key, not across keys: the rows may be logged in any order.
        def bus_rows():
            text = log.read_text() if log.exists() else ""
            whole = text.split("\n")[:-1]  # a line still being written is not read yet
            return [json.loads(line) for line in whole if '"source": "bus"' in line]
        assert wait_for(lambda: len(bus_rows()) >= 3
                        and srv.rejects.snapshot() == {"bad_value": 2, "unknown_robot": 1}), srv.rejects.snapshot()
        assert sorted((r["event"], r["robot_id"], r["reason"]) for r in bus_rows()) == sorted([
            (bus.EVENT_ESCAPE, 1, esc), (bus.EVENT_CAMERA_OFF, 2, cam), (bus.EVENT_ESCAPE, 1, "old agent host")])
        assert "forged abort" not in log.read_text() and "robot 2 as 1" not in log.read_text()
    finally:
        c.close()
    s.stop()
    metrics = json.loads((srv.records.dir / "metrics.json").read_text())
    assert metrics["rejects"] == {"bad_value": 2, "unknown_robot": 1}
    assert metrics["agent_events_on_run_key"] == 1
