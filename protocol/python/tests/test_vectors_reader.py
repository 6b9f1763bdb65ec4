"""The Python golden-vector reader: the README grammar, file:line errors, locating the dir."""
from __future__ import annotations

import pytest

from mas_protocol import vectors

TEXT = """# header comment

a_1 | bus.pose | 01 ff*3 00 | x=1.5 n=-4 s="a \\"b\\\\ c" l=1,-2,3 e=1e-3 reject=bad_size
b | serial.bin.req |  |
c | serial.ascii.rep | 7f | r=bad_value w="two words" empty=""
"""


def test_parses_tokens_runs_and_every_value_kind():
    a, b, c = vectors.parse_text(TEXT, "t.vec")
    assert (a.name, a.message, a.data, a.line) == ("a_1", "bus.pose", b"\x01\xff\xff\xff\x00", 3)
    assert a.fields == {"x": 1.5, "n": -4, "s": 'a "b\\ c', "l": [1, -2, 3], "e": 1e-3,
                        "reject": "bad_size"}
    assert isinstance(a.fields["n"], int) and a.reject == "bad_size"
    assert (b.data, b.fields, b.reject) == (b"", {}, None)
    assert c.fields == {"r": "bad_value", "w": "two words", "empty": ""}
    assert a.where == "t.vec:3: a_1"


def test_format_bytes_is_the_inverse_of_parse_bytes():
    data = bytes([1, 2, 2, 2, 2, 3, 0, 0, 0]) + bytes(1000)
    text = vectors.format_bytes(data)
    assert text == "01 02*4 03 00*1003"
    assert vectors.parse_bytes(text) == data


@pytest.mark.parametrize("line,message", [
    ("a | m | zz | ", "bad byte token"),
    ("a | m | 0F | ", "bad byte token"),
    ("a | m | 00*0 | ", "bad run length"),
    ("a | m | 00", "want four fields"),
    ("A | m | 00 | ", "bad vector name"),
    ("a | M | 00 | ", "bad message type"),
    ("a | m | 00 | x", "field without"),
    ("a | m | 00 | x=", "empty value"),
    ('a | m | 00 | s="open', "unterminated string"),
    ('a | m | 00 | s="a\\n"', "bad escape"),
    ("a | m | 00 | x=1 x=2", "duplicate field"),
    ("a | m | 00 | x=1,", "bad value"),
    ("a | m | 00 | x=1.2.3", "bad value"),
])
def test_malformed_line_names_file_and_line(line, message):
    with pytest.raises(vectors.VectorFileError) as e:
        vectors.parse_text("# ok\n" + line + "\n", "bad.vec")
    assert str(e.value).startswith("bad.vec:2: ") and message in str(e.value)
    assert e.value.line == 2


def test_duplicate_vector_names_are_an_error():
    with pytest.raises(vectors.VectorFileError, match=r"x.vec:3: duplicate vector name 'a'"):
        vectors.parse_text("a | m | 00 | \n\na | m | 01 | \n", "x.vec")


def test_vectors_dir_is_found_and_env_overrides(tmp_path, monkeypatch):
    monkeypatch.delenv("MAS_VECTORS_DIR", raising=False)
    assert (vectors.vectors_dir() / "bus.vec").is_file()
    (tmp_path / "mine.vec").write_text("only | bus.pose | 50 | \n", encoding="utf-8")
    monkeypatch.setenv("MAS_VECTORS_DIR", str(tmp_path))
    assert vectors.vectors_dir() == tmp_path
    assert [v.name for v in vectors.load_named("mine.vec")] == ["only"]
    monkeypatch.setenv("MAS_VECTORS_DIR", str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="MAS_VECTORS_DIR"):
        vectors.vectors_dir()
