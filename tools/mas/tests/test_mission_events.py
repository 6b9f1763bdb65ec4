"""The tool's run events are numbered: receivers drop a repeated (epoch, seq, event, robot)
(protocol/bus.md, Epochs and sequence numbers), so with the seq 0 the tool used to send, a
second abort or a second robot-dropped report of the same robot looked like a repeat."""
import time

from mas_protocol import bus, zsession

from mas_cli import components, mission


def test_the_tools_run_events_have_increasing_seqs():
    endpoint = f"tcp/127.0.0.1:{components.free_port()}"
    server = zsession.open_rendezvous(endpoint)
    got = []
    sub = server.declare_subscriber("mas/event", lambda s: got.append(bus.decode(s.payload.to_bytes(), "event")))
    prog = mission.Progress(endpoint, "mas")
    try:
        end = time.monotonic() + 30
        while len(got) < 4:          # until the subscription is known, puts go nowhere
            assert time.monotonic() < end, "no event reached the subscriber"
            prog.publish_event("mas", bus.EVENT_ROBOT_DROPPED, "robot 2 lost", robot_id=2)
            time.sleep(0.05)
    finally:
        prog.close()
        sub.undeclare()
        server.close()
    assert len({e.epoch for e in got}) == 1 and got[0].epoch == bus.PROCESS_EPOCH
    seqs = [e.seq for e in got]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), seqs      # 1 apart, none repeated
    # the next event of the process, from any of its sessions, goes on from there
    assert mission._next_event_seq() == seqs[-1] + 1
