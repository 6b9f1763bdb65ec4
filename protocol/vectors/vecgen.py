"""What the golden-vector generators (gen_bus_vectors.py, gen_clock_vectors.py) share: the
line format of a .vec file (name | family.message | hex bytes | fields) and the write-or-check
command line."""
from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import Callable

_RUN = re.compile(rb"(.)\1*", re.S)


def fmt_bytes(data: bytes) -> str:
    """Space-separated hex, runs of 4 or more equal bytes as hh*N."""
    toks = []
    for m in _RUN.finditer(data):
        n = m.end() - m.start()
        h = f"{data[m.start()]:02x}"
        toks += [f"{h}*{n}"] if n >= 4 else [h] * n
    return " ".join(toks)


def fmt_value(v) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else repr(v))
    if isinstance(v, str):
        if v.isidentifier() and v.isascii() and v not in ("nan", "inf"):
            return v
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return ",".join(str(int(x)) for x in v)
    return str(v)


class VecLines(list):
    """The lines of one .vec file being generated, for one message family ("bus", "clock")."""

    def __init__(self, family: str):
        super().__init__()
        self.family = family

    def vec(self, name: str, message: str, data: bytes, **fields) -> None:
        body = " ".join(f"{k}={fmt_value(v)}" for k, v in fields.items())
        self.append(f"{name} | {self.family}.{message} | {fmt_bytes(data)} | {body}")

    def section(self, title: str) -> None:
        self.append("")
        self.append(f"# {title}")

    def count(self) -> int:
        return sum(1 for ln in self if ln and not ln.startswith("#"))


def main(out: Path, lines: VecLines, generate: Callable[[], str], doc: str | None,
         generator: str) -> int:
    """Writes `out` from generate(), or with --check fails when it is out of date."""
    ap = argparse.ArgumentParser(description=doc)
    ap.add_argument("--check", action="store_true", help=f"fail if {out.name} is out of date")
    args = ap.parse_args()
    text = generate()
    if args.check:
        if not out.exists() or out.read_text(encoding="utf-8") != text:
            print(f"{out.name} is out of date: run {generator}", file=__import__("sys").stderr)
            return 1
        return 0
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out.name}: {lines.count()} vectors")
    return 0
