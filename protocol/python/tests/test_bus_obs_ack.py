"""The observation acknowledgement (kind A): what it covers, and its bitmap helper."""
from __future__ import annotations

import pytest

from mas_protocol import bus


def test_an_ack_covers_the_seqs_before_next_and_the_bits_of_its_window_of_its_epoch_only():
    a = bus.ObsAck(3, 0, 1.0, obs_epoch=7, next_seq=68,
                   acked=bus.ack_bitmap(68, [69, 72, 68 + 256, 68 + 257, 60]))
    assert a.covers(7, 67) and a.covers(7, 0)
    assert not a.covers(7, 68)            # the oldest hole
    assert a.covers(7, 69) and not a.covers(7, 70) and a.covers(7, 72)
    assert a.covers(7, 68 + 256)
    assert not a.covers(7, 68 + 257)      # beyond the window: left out of the bitmap
    assert not a.covers(8, 67)            # another agent epoch
    wrapped = bus.ObsAck(3, 0, 1.0, obs_epoch=7, next_seq=2)
    assert wrapped.covers(7, 0xFFFFFFFF)
    assert bus.decode(a.encode(), "obs_ack") == a


def test_an_ack_with_a_bitmap_of_the_wrong_length_cannot_be_encoded():
    with pytest.raises(bus.EncodeError):
        bus.ObsAck(3, 0, 1.0, 7, 68, acked=bytes(31)).encode()
    with pytest.raises(bus.EncodeError):
        bus.ObsAck(bus.NO_ROBOT, 0, 1.0, 7, 68).encode()
    assert bus.key_obs_ack("mas", 3) == "mas/ack/obs/3"
