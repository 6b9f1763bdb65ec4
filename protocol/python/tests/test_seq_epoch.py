"""Sender epochs in the bus header and the receiver's sequence rule (mas_protocol.seq): what
broke was a restarted sender dropped as duplicates and a forged jump freezing a receiver."""
from __future__ import annotations

import json

import pytest

from mas_protocol import bus
from mas_protocol.seq import MAX_JUMP, RECENT, RESYNC_AFTER, SeqTracker


def test_every_payload_carries_its_senders_epoch():
    msgs = [bus.Pose(1, 2, 3.0, 4.0, 5.0, 6.0, 0.5, True, epoch=7),
            bus.Observation(1, 2, 3.0, [bus.ObsEntry(1, 0, 3.0, 4.0)], epoch=0xFFFFFFFF),
            bus.Heartbeat(1, 0, 0.0, 1, 1, 0, epoch=0), bus.MapRequest(epoch=9),
            bus.Event(1, 2, 3.0, 4.0, 0.5, 3, "why", epoch=11),
            bus.TrackingStatus(1, 0, 0.0, 1.0, 0.0, 0, 0, epoch=12)]
    for m in msgs:
        b = m.encode()
        assert b[1] == bus.VERSION == 2
        assert int.from_bytes(b[4:8], "little") == m.epoch
        assert bus.decode(b).epoch == m.epoch
    assert bus.decode(bus.encode_pose(1, 2, 3.0, 4.0, 5.0, 6.0, 0.5, True, 42)).epoch == 42


def test_default_epoch_is_the_process_epoch_and_new_epochs_differ():
    assert bus.Pose(1, 2, 3.0, 4.0, 5.0, 6.0, 0.5, True).epoch == bus.PROCESS_EPOCH != 0
    assert bus.decode(bus.encode_pose(1, 2, 3.0, 4.0, 5.0, 6.0, 0.5, True)).epoch == bus.PROCESS_EPOCH
    epochs = {bus.new_epoch() for _ in range(50)}
    assert len(epochs) == 50 and 0 not in epochs
    with pytest.raises(bus.EncodeError):
        bus.Heartbeat(1, 0, 0.0, 1, 1, 0, epoch=1 << 32).encode()


def test_old_version_1_payload_is_rejected_with_a_clear_reason():
    v1 = b"O\x01\x05\x00" + (3).to_bytes(4, "little") + bytes(8)   # layout 1: no epoch
    with pytest.raises(bus.DecodeError) as e:
        bus.decode(v1, "obs")
    assert e.value.reason == "bad_version"
    assert "version 1" in str(e.value) and "epoch" in str(e.value)


def test_restarted_sender_is_recognised_by_its_new_epoch():
    t = SeqTracker()
    for s in range(115):
        assert t.check(100, s).accept
    v = t.check(200, 0)                    # restarted: seq 0 after 114
    assert v.accept and v.restart
    assert all(t.check(200, s).accept for s in range(1, 108))
    assert (t.restarts, t.duplicates, t.gaps, t.accepted) == (1, 0, 0, 115 + 108)


def test_forged_sequence_jump_does_not_freeze_receiver():
    t = SeqTracker()
    for s in range(10):
        t.check(5, s)
    v = t.check(5, 9 + 999 + MAX_JUMP)     # one forged far jump
    assert not v.accept and v.reason == "seq_jump"
    assert all(t.check(5, s).accept for s in range(10, 20))
    assert (t.gaps, t.jumps) == (0, 1)


def test_gaps_are_counted_and_a_fuzzed_seq_does_not_inflate_them():
    t = SeqTracker()
    t.check(1, 10)
    assert t.check(1, 13).gap == 2
    assert not t.check(1, 13 + (1 << 31)).accept
    assert not t.check(1, 12).accept and t.duplicates == 1
    assert t.check(1, 14).accept and t.gaps == 2


def test_a_real_sender_that_jumped_takes_over_after_resync_after_messages():
    t = SeqTracker()
    t.check(1, 0)
    far = 5 * MAX_JUMP
    out = [t.check(1, far + k) for k in range(RESYNC_AFTER + 2)]
    assert [v.accept for v in out] == [False] * (RESYNC_AFTER - 1) + [True] * 3
    assert out[RESYNC_AFTER - 1].resync and t.resyncs == 1 and t.gaps == 0


def test_wrap_around_is_a_step_of_one():
    t = SeqTracker()
    t.check(3, 0xFFFFFFFF)
    v = t.check(3, 0)
    assert v.accept and v.gap == 0


def test_state_round_trip_counts_gaps_from_where_it_left_off():
    t = SeqTracker()
    t.check(8, 40)
    u = SeqTracker()
    u.restore(t.state())
    assert u.check(8, 45).gap == 4
    assert SeqTracker().state() is None


def test_window_forged_step_ahead_costs_a_running_sender_nothing():
    """The issue's case: one forged observation with seq + 999 (within max_jump)."""
    t = SeqTracker(window=MAX_JUMP)
    for s in range(10):
        assert t.check(5, s, digest=("real", s)).accept
    assert t.check(5, 9 + 999, digest="forged").accept        # cannot be told from a real gap
    assert t.gaps == 998
    for s in range(10, 1100):                                 # every real one, including 1008
        assert t.check(5, s, digest=("real", s)).accept, s
    assert t.gaps == 0 and t.reverts == 1 and t.duplicates == 0
    assert not t.check(5, 500, digest=("real", 500)).accept   # a true repeat is a duplicate
    assert t.duplicates == 1


def test_window_late_message_fills_its_gap_but_not_before_the_first():
    t = SeqTracker(window=100)
    t.check(1, 50)
    assert t.check(1, 53).gap == 2 and t.gaps == 2
    v = t.check(1, 51)
    assert v.accept and v.late and t.gaps == 1
    assert not t.check(1, 51).accept                           # now seen
    assert not t.check(1, 49).accept                           # before the epoch's first
    assert not t.check(1, 53 - 101).accept                     # beyond the window


def test_resumed_tracker_accepts_the_first_message_after_an_outage_and_counts_its_gap():
    t = SeqTracker(window=MAX_JUMP)
    t.restore([9, 100])
    v = t.check(9, 130)                                        # sent while the receiver was down
    assert v.accept and v.gap == 29
    assert t.check(9, 120).late                                # its resend of one missed
    assert not t.check(9, 90).accept                           # replayed from before the outage


def test_resumed_tracker_refuses_a_forged_far_jump_that_comes_first():
    """The soak: the state server restarted, a forged seq + 5000 with the real epoch reached it
    before the agent's next observation; the real ones after it were rejected as duplicates."""
    t = SeqTracker(window=256)
    t.restore([9, 129])
    assert t.check(9, 129 + 5000).reason == "seq_jump"
    for s in (130, 131, 132):
        assert t.check(9, s).accept
    assert t.last == 132 and t.gaps == 0


def test_resumed_tracker_re_anchors_a_sender_that_moved_far_on_and_takes_its_resends():
    t = SeqTracker(window=256)
    t.restore([9, 100])
    far = 100 + 5 * MAX_JUMP
    assert not t.check(9, far).accept and not t.check(9, far + 1).accept
    v = t.check(9, far + 2)                                    # third in a run: re-anchored
    assert v.accept and v.resync
    assert t.check(9, far).late and t.check(9, far + 1).late   # the resends of the two refused
    assert t.gaps == 0 and not t.check(9, far + 1).accept


def test_window_forged_message_that_took_the_next_seq_costs_the_real_one_nothing():
    """The soak's forged seq + 1 with the real epoch, just before the real seq + 1."""
    t = SeqTracker(window=MAX_JUMP)
    t.check(1, 0, digest="a")
    assert t.check(1, 1, digest="forged").accept
    v = t.check(1, 1, digest="b")                              # the real one
    assert v.accept and v.late and t.collisions == 1
    assert not t.check(1, 1, digest="b").accept                # a true repeat
    assert not t.check(1, 1, digest="c").accept                # one collision per seq
    assert t.duplicates == 2 and t.check(1, 2, digest="d").gap == 0
    for s in range(3, 3 + 2 * RECENT):
        t.check(1, s, digest=s)
    assert not t.check(1, 2, digest="e").accept                # older than RECENT: a duplicate


def test_window_state_stays_bounded_under_random_sequence_numbers():
    import random
    rng = random.Random(4)
    t = SeqTracker(window=MAX_JUMP)
    for _ in range(20000):
        t.check(1, rng.getrandbits(32), digest=rng.getrandbits(32))
    assert len(t._holes) <= 1.25 * MAX_JUMP + 1 and len(t._jumped) <= 1.25 * MAX_JUMP + 1
    assert t.gaps < 20000 * MAX_JUMP      # not ~2^31 per fuzzed sample
    quiet = SeqTracker(window=MAX_JUMP)
    for s in range(5000):
        quiet.check(2, s, digest=s)
    assert not quiet._holes and not quiet._jumped    # nothing lost, nothing kept


def _real(t, seqs, now=None):
    return [t.check(5, s, digest=s, now=None if now is None else now + 0.1 * s).accept for s in seqs]


def test_forged_jump_is_undone_when_the_sender_continues_from_before_it():
    t = SeqTracker(window=MAX_JUMP)
    _real(t, range(10))
    assert t.check(5, 9 + 999, digest=-1).accept
    out = [t.check(5, s, digest=s) for s in range(10, 10 + RESYNC_AFTER)]
    assert all(v.accept and v.late for v in out) and [v.reverted for v in out][-1]
    assert t.last == 9 + RESYNC_AFTER and t.reverts == 1 and t.gaps == 0
    assert all(_real(t, range(10 + RESYNC_AFTER, 1100)))      # 1008 is a plain step now
    assert (t.gaps, t.duplicates, t.collisions) == (0, 0, 0)
    assert t.state() == {"epoch": 5, "last": 1099, "recent": [[s, s] for s in range(1092, 1100)]}


def test_a_real_jump_is_kept_when_the_sender_continues_from_it():
    t = SeqTracker(window=MAX_JUMP)
    _real(t, range(10))
    assert all(_real(t, [50, 51, 52]))                         # 10..49 lost
    assert all(_real(t, [10, 11, 12]))                         # late: they fill holes, no revert
    assert t.reverts == 0 and t.last == 52 and t.gaps == 40 - 3


def test_forged_jump_then_server_restart_loses_no_real_observation():
    """What broke in the soak: the checkpoint kept only the forged seq, and the resumed
    server rejected the real ones behind it as duplicates until three re-anchored it."""
    t = SeqTracker(window=MAX_JUMP)
    _real(t, range(10))
    t.check(5, 9 + 999, digest=-1)
    _real(t, [10])
    u = SeqTracker(window=MAX_JUMP)
    u.restore(json.loads(json.dumps(t.state())))               # through a JSON checkpoint
    assert all(_real(u, range(11, 1100)))
    assert (u.duplicates, u.gaps, u.reverts) == (0, -(998 - 1), 1)   # t counted the 998 holes
    assert t.gaps + u.gaps == 0


def test_old_checkpoint_state_without_holes_still_restores():
    u = SeqTracker(window=MAX_JUMP)
    u.restore([9, 100])
    assert u.check(9, 103).gap == 2 and u.state()["holes"] == [[101, 2]]


def test_replay_applies_a_resync_whose_rejected_run_was_not_logged():
    t = SeqTracker(window=MAX_JUMP)
    t.replay(5, 0, 0)
    t.replay(5, 20000, 1)                                      # live: the 3rd of a far run
    assert (t.last, t.accepted, t.resyncs, t.jumps) == (20000, 2, 1, 0)
    t.replay(5, 20001, 2)
    assert t.accepted == 3 and t.gaps == 0


def test_forged_epoch_while_the_sender_is_live_is_rejected_as_epoch_conflict():
    """What broke: a forged fresh epoch reset the receiver (counted as a restart) and took the
    real sender's seq state with it."""
    t = SeqTracker(window=MAX_JUMP)
    _real(t, range(10), now=0.0)
    v = t.check(0xF0F0, 123, digest=1, now=1.0)               # 0.1 s after the real seq 9
    assert not v.accept and v.reason == "epoch_conflict"
    assert all(_real(t, range(10, 20), now=0.0))
    assert (t.restarts, t.conflicts, t.gaps, t.epoch) == (0, 1, 0, 5)


def test_new_epoch_takes_over_after_takeover_s_of_silence_and_the_old_one_is_then_stale():
    t = SeqTracker(takeover_s=1.0)
    for s in range(5):
        t.check(1, s, now=0.25 * s)
    assert t.check(2, 0, now=1.5).reason == "epoch_conflict"
    v = t.check(2, 0, now=2.0)                                 # 1 s after the old one's last
    assert v.accept and v.restart
    assert all(t.check(2, s, now=2.0 + 0.25 * s).accept for s in range(1, 5))
    old = t.check(1, 5, now=3.1)
    assert not old.accept and old.reason == "stale_epoch"
    assert (t.stale, t.conflicts, t.restarts) == (1, 1, 1)
    assert t.check(2, 5, now=3.25).accept


def test_forged_epoch_after_a_silence_is_undone_by_the_real_senders_next_message():
    t = SeqTracker(window=MAX_JUMP)
    for s in range(5):
        t.check(1, s, digest=s, now=2.0 * s)                   # one message per 2 s
    t.check(1, 7, digest=7, now=8.5)                           # 5 and 6 lost: two holes
    assert t.check(0xBAD, 77, digest=-1, now=10.0).restart    # silent 1.5 s: taken over
    v = t.check(1, 5, digest=5, now=10.5)                      # late, into its old hole
    assert v.accept and v.reclaim and v.late and t.epoch == 1
    assert t.check(1, 8, digest=8, now=11.0).gap == 0
    assert not t.check(0xBAD, 78, digest=-2, now=11.2).accept
    assert (t.reclaims, t.gaps) == (1, 1)


def test_without_a_time_another_epoch_takes_over_at_once():
    t = SeqTracker()
    t.check(1, 0, now=0.0)
    assert t.check(2, 0).restart and t.check(3, 0).restart and t.restarts == 2


def test_a_restart_before_a_forged_jump_was_undone_counts_its_holes_as_no_gaps():
    """The quick soak's 2991 gaps: a forged seq + 999, then the agent host restarted."""
    t = SeqTracker(window=MAX_JUMP)
    _real(t, range(10), now=0.0)
    t.check(5, 9 + 999, digest=-1, now=1.1)
    t.check(5, 10, digest=10, now=1.2)                        # one late real one, then killed
    assert t.gaps == 997
    assert t.check(6, 0, digest=0, now=5.0).restart           # its new incarnation
    assert t.gaps == 0


def test_observations_an_agent_sent_before_the_server_saw_its_new_epoch_are_still_taken_late():
    # The agent host restarted while the state server was down: the server's first observation
    # of the new epoch is seq 4, and seqs 0-3 arrive later (re-sent): with from_zero they are
    # holes, taken late, instead of duplicates behind the first.
    t = SeqTracker(window=1000, from_zero=True)
    assert t.check(7, 4).gap == 4 and t.gaps == 4
    assert all(t.check(7, s).late for s in (2, 0, 3, 1)) and t.gaps == 0
    assert t.check(7, 2).reason == "duplicate"
    t.check(9, 1500)                       # beyond the window: nothing kept below it
    assert t.gaps == 0 and t.check(9, 3).reason == "duplicate"
    plain = SeqTracker(window=1000)
    plain.check(7, 4)
    assert plain.check(7, 0).reason == "duplicate" and plain.gaps == 0
