"""Every bus.vec vector through the Python codec: decode, check fields, re-encode to the same
bytes; every malformed one rejected with its reason; an altered vector must fail."""
from __future__ import annotations

import subprocess
import sys

import pytest

from mas_protocol import bus, vectors

ALL = vectors.load_named("bus.vec")
GOOD = [v for v in ALL if v.reject is None]
BAD = [v for v in ALL if v.reject is not None]


def test_file_covers_every_payload_kind():
    kinds = {v.message for v in GOOD}
    assert kinds == {f"bus.{n}" for n in bus.NAMES}
    assert {v.message for v in BAD} == kinds
    assert len(GOOD) >= 20 and len(BAD) >= 60


@pytest.mark.parametrize("vec", GOOD, ids=[v.name for v in GOOD])
def test_good_vector_decodes_and_reencodes(vec, field_mismatches):
    msg = bus.decode(vec.data, expect=vec.message)
    assert field_mismatches(vec, msg) == [], vec.where
    assert msg.encode() == vec.data, vec.where


@pytest.mark.parametrize("vec", BAD, ids=[v.name for v in BAD])
def test_malformed_vector_is_rejected_with_its_reason(vec):
    with pytest.raises(bus.DecodeError) as err:
        bus.decode(vec.data, expect=vec.message)
    assert err.value.reason == vec.reject, f"{vec.where}: {err.value}"


def check(vec, mismatches) -> list[str]:
    """What the vector test checks, as a list of failures (empty = passes)."""
    try:
        msg = bus.decode(vec.data, expect=vec.message)
    except bus.DecodeError as e:
        return [f"rejected: {e}"]
    bad = mismatches(vec, msg)
    if msg.encode() != vec.data:
        bad.append("re-encoded bytes differ")
    return bad


def test_altered_vectors_fail_the_comparison(field_mismatches):
    def check_(v):
        return check(v, field_mismatches)

    pose = next(v for v in GOOD if v.name == "pose_basic")
    assert check_(pose) == []
    flipped = vectors.Vector(pose.name, pose.message,
                             pose.data[:28] + bytes([pose.data[28] ^ 1]) + pose.data[29:],
                             pose.fields)
    assert any(m.startswith("x:") for m in check_(flipped))
    wrong_field = vectors.Vector(pose.name, pose.message, pose.data,
                                 {**pose.fields, "seq": 8})
    assert check_(wrong_field) == ["seq: want 8, got 7"]
    reserved = vectors.Vector(pose.name, pose.message, pose.data[:-1] + b"\x01", pose.fields)
    assert check_(reserved) == ["re-encoded bytes differ"]
    ev = next(v for v in GOOD if v.name == "event_complete")
    renamed = vectors.Vector(ev.name, ev.message, ev.data, {**ev.fields, "reason": "x"})
    assert len(check_(renamed)) == 1


def test_generator_output_matches_committed_file():
    gen = vectors.vectors_dir() / "gen_bus_vectors.py"
    r = subprocess.run([sys.executable, str(gen), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
