"""Reader of the golden vector files (protocol/vectors/README.md): one vector per line,
`name | message | bytes | fields`, shared by the C, C++ and Python codec tests."""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

# A field value: int, float, str or list of ints (README "fields").
Value = Union[int, float, str, list]

_NAME_RE = re.compile(r"[a-z0-9_]+\Z")
_MESSAGE_RE = re.compile(r"[a-z0-9_]+(\.[a-z0-9_]+)*\Z")
_KEY_RE = re.compile(r"[a-z_][a-z0-9_]*\Z")
_HEX_RE = re.compile(r"([0-9a-f]{2})(?:\*([0-9]+))?\Z")
_INT_RE = re.compile(r"-?[0-9]+\Z")
_FLOAT_RE = re.compile(r"-?([0-9]+\.[0-9]*|\.[0-9]+|[0-9]+(\.[0-9]*)?[eE][-+]?[0-9]+|"
                       r"[0-9]+\.[0-9]*[eE][-+]?[0-9]+|inf|nan)\Z")
_LIST_RE = re.compile(r"-?[0-9]+(,-?[0-9]+)+\Z")
# A bare word is a string too (`reject=bad_size` as in the README).
_WORD_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_RUN_RE = re.compile(rb"(.)\1*", re.S)
# Upper bound of one `hh*N` run, so a typo cannot ask for gigabytes.
MAX_RUN = 1 << 26


class VectorFileError(ValueError):
    """A malformed vector file; the message starts with `file:line:`."""

    def __init__(self, path: str, line: int, message: str):
        super().__init__(f"{path}:{line}: {message}")
        self.path = path
        self.line = line


@dataclass
class Vector:
    name: str
    message: str
    data: bytes
    fields: dict = field(default_factory=dict)
    path: str = ""
    line: int = 0

    @property
    def reject(self) -> str | None:
        """The reason this malformed vector must be rejected with, or None for a good one."""
        value = self.fields.get("reject")
        return None if value is None else str(value)

    @property
    def where(self) -> str:
        return f"{self.path}:{self.line}: {self.name}"


def parse_bytes(text: str) -> bytes:
    """Bytes field: space-separated `hh` or `hh*N` tokens; raises ValueError."""
    out = bytearray()
    for tok in text.split():
        m = _HEX_RE.match(tok)
        if not m:
            raise ValueError(f"bad byte token {tok!r} (want two lower-case hex digits or hh*N)")
        count = 1 if m.group(2) is None else int(m.group(2))
        if count < 1 or count > MAX_RUN:
            raise ValueError(f"bad run length in {tok!r} (1..{MAX_RUN})")
        out += bytes([int(m.group(1), 16)]) * count
    return bytes(out)


def format_bytes(data: bytes, min_run: int = 4) -> str:
    """Inverse of parse_bytes: runs of at least `min_run` equal bytes become `hh*N`."""
    toks = []
    for m in _RUN_RE.finditer(data):
        run = m.end() - m.start()
        h = f"{data[m.start()]:02x}"
        toks += [f"{h}*{run}"] if run >= min_run else [h] * run
    return " ".join(toks)


def parse_value(text: str) -> Value:
    """One field value (without its key); raises ValueError."""
    if text.startswith('"'):
        s, end = _scan_string(text, 0)
        if end != len(text):
            raise ValueError(f"junk after string: {text[end:]!r}")
        return s
    if _INT_RE.match(text):
        return int(text)
    if _FLOAT_RE.match(text):
        return float(text)
    if _LIST_RE.match(text):
        return [int(v) for v in text.split(",")]
    if _WORD_RE.match(text):
        return text
    raise ValueError(f"bad value {text!r} (want int, float, \"string\", word or int,int,...)")


def _scan_string(text: str, start: int) -> tuple[str, int]:
    """Quoted string starting at text[start] == '"'; returns (value, index after the quote)."""
    out = []
    i = start + 1
    while i < len(text):
        c = text[i]
        if c == "\\":
            if i + 1 >= len(text) or text[i + 1] not in '"\\':
                raise ValueError("bad escape in string (only \\\" and \\\\)")
            out.append(text[i + 1])
            i += 2
        elif c == '"':
            return "".join(out), i + 1
        else:
            out.append(c)
            i += 1
    raise ValueError("unterminated string")


def parse_fields(text: str) -> dict:
    """`key=value key="a b" ...`; strings may contain spaces; raises ValueError."""
    fields: dict = {}
    i, n = 0, len(text)
    while i < n:
        if text[i] == " ":
            i += 1
            continue
        eq = text.find("=", i)
        if eq < 0:
            raise ValueError(f"field without '=': {text[i:]!r}")
        key = text[i:eq]
        if not _KEY_RE.match(key):
            raise ValueError(f"bad field key {key!r}")
        if key in fields:
            raise ValueError(f"duplicate field {key!r}")
        if eq + 1 < n and text[eq + 1] == '"':
            value, i = _scan_string(text, eq + 1)
            if i < n and text[i] != " ":
                raise ValueError(f"junk after string of field {key!r}")
        else:
            end = text.find(" ", eq + 1)
            end = n if end < 0 else end
            raw = text[eq + 1:end]
            if not raw:
                raise ValueError(f"empty value of field {key!r}")
            value = parse_value(raw)
            i = end
        fields[key] = value
    return fields


def parse_line(line: str) -> tuple[str, str, bytes, dict] | None:
    """One line; None for comments and blank lines; raises ValueError on a malformed one."""
    line = line.rstrip("\r\n")
    if not line.strip() or line.lstrip().startswith("#"):
        return None
    parts = line.split(" | ", 3)
    if len(parts) == 3 and parts[2].endswith(" |"):
        parts = [parts[0], parts[1], parts[2][:-2], ""]
    elif len(parts) == 4 and parts[3].rstrip() == "|":
        parts[3] = ""
    if len(parts) != 4:
        raise ValueError("want four fields `name | message | bytes | fields`")
    name, message, data, fields = parts
    if not _NAME_RE.match(name):
        raise ValueError(f"bad vector name {name!r} (want [a-z0-9_]+)")
    if not _MESSAGE_RE.match(message):
        raise ValueError(f"bad message type {message!r}")
    return name, message, parse_bytes(data), parse_fields(fields.strip())


def parse_text(text: str, path: str = "<string>") -> list[Vector]:
    vectors: list[Vector] = []
    seen: dict[str, int] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        try:
            parsed = parse_line(line)
        except ValueError as e:
            raise VectorFileError(path, lineno, str(e)) from None
        if parsed is None:
            continue
        name, message, data, fields = parsed
        if name in seen:
            raise VectorFileError(path, lineno, f"duplicate vector name {name!r} "
                                                f"(first on line {seen[name]})")
        seen[name] = lineno
        if "reject" in fields and not isinstance(fields["reject"], str):
            fields["reject"] = str(fields["reject"])
        vectors.append(Vector(name, message, data, fields, path, lineno))
    return vectors


def load(path: str | os.PathLike) -> list[Vector]:
    """All vectors of one file; VectorFileError names file:line of the first problem."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise VectorFileError(str(p), 0, f"not UTF-8: {e}") from None
    return parse_text(text, str(p))


def vectors_dir() -> Path:
    """protocol/vectors of this checkout (the package lives in protocol/python/mas_protocol),
    or $MAS_VECTORS_DIR when set."""
    env = os.environ.get("MAS_VECTORS_DIR")
    if env:
        d = Path(env)
    else:
        d = Path(__file__).resolve().parent.parent.parent / "vectors"
    if not d.is_dir():
        raise FileNotFoundError(f"vectors directory not found: {d} (set MAS_VECTORS_DIR)")
    return d


def load_named(filename: str) -> list[Vector]:
    """Vectors of one file of the vectors dir, e.g. load_named("bus.vec")."""
    return load(vectors_dir() / filename)
