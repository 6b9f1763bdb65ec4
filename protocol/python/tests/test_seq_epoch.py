"""Sender epochs in the bus header and the receiver's sequence rule (mas_protocol.seq): what
broke was a restarted sender dropped as duplicates and a forged jump freezing a receiver."""
from __future__ import annotations

import pytest

from mas_protocol import bus
from mas_protocol.seq import MAX_JUMP, RESYNC_AFTER, SeqTracker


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
    assert t.gaps == 0 and t.collisions == 1 and t.duplicates == 0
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
    v = t.check(9, 100 + 5 * MAX_JUMP)                         # sent while the receiver was down
    assert v.accept and v.gap == 5 * MAX_JUMP - 1
    assert not t.check(9, 90).accept                           # replayed from before the outage


def test_window_same_seq_other_payload_in_sequence_is_still_a_duplicate():
    t = SeqTracker(window=MAX_JUMP)
    t.check(1, 0, digest="a")
    t.check(1, 1, digest="b")
    assert not t.check(1, 1, digest="c").accept and t.duplicates == 1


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
