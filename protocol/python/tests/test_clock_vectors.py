"""Every clock.vec vector through the Python codec: decode, check fields, re-encode to the same
bytes; every malformed one rejected with its reason; the file is what the generator writes."""
import subprocess
import sys

import pytest

from mas_protocol import bus, clock_offset as co, vectors

CODECS = {"clock.request": co.ClockRequest, "clock.reply": co.ClockReply}
ALL = vectors.load_named("clock.vec")


def test_file_has_good_and_malformed_vectors_of_both_messages():
    assert {v.message for v in ALL if v.reject is None} == set(CODECS)
    assert {v.message for v in ALL if v.reject is not None} == set(CODECS)


@pytest.mark.parametrize("v", ALL, ids=[v.name for v in ALL])
def test_vector(v):
    cls = CODECS[v.message]
    if v.reject is not None:
        with pytest.raises(bus.DecodeError) as e:
            cls.decode(v.data)
        assert e.value.reason == v.reject, v.where
        return
    msg = cls.decode(v.data)
    for k, want in v.fields.items():
        assert getattr(msg, k) == want, f"{v.where}: {k}"
    assert msg.encode() == v.data, v.where


def test_clock_vec_is_up_to_date():
    gen = vectors.vectors_dir() / "gen_clock_vectors.py"
    r = subprocess.run([sys.executable, str(gen), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
