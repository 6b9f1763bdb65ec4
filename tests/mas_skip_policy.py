"""No silent skips: every skipped (or xfailed) test must be listed, with its reason, in the one
committed allow-list (tests/allowed_skips.txt). Used two ways:

- as a pytest plugin (loaded by the root conftest.py): records every skip, lists the unlisted
  ones in the terminal summary, makes the session fail when there is one, and with
  --skip-report=FILE writes {"skipped": [...], "unlisted": [...]} for scripts/test;
- as a command for ctest's log: `python tests/mas_skip_policy.py ctest LOG [--allowed FILE]`
  prints the unlisted skipped ctest tests and exits 1 when there is one.

Allow-list lines: `<test id> | <reason>`; `#` starts a comment. A pytest id is a node id
(fnmatch patterns allowed, e.g. a parameter set `[True-*]`); a ctest id is `ctest:<name>`.
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

DEFAULT_ALLOWED = Path(__file__).resolve().parent / "allowed_skips.txt"


class AllowListError(ValueError):
    """A malformed allow-list line (named by file and line number)."""


@dataclass(frozen=True)
class Skip:
    test: str       # pytest node id or "ctest:<name>"
    reason: str


def load_allowed(path: Path) -> dict[str, str]:
    """pattern -> reason. A missing file is an empty list; a line without a reason is an error."""
    path = Path(path)
    if not path.exists():
        return {}
    allowed: dict[str, str] = {}
    for n, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        test, sep, reason = (s.strip() for s in line.partition("|"))
        if not sep or not test or not reason:
            raise AllowListError(f"{path}:{n}: expected '<test id> | <reason>', got {raw.strip()!r}")
        if test in allowed:
            raise AllowListError(f"{path}:{n}: {test!r} is listed twice")
        allowed[test] = reason
    return allowed


def unlisted(skips: list[Skip], allowed: dict[str, str]) -> list[Skip]:
    return [s for s in skips if not any(fnmatch.fnmatchcase(s.test, pat) for pat in allowed)]


def ctest_skips(log: str) -> list[Skip]:
    """Skipped or disabled tests from ctest's output ("The following tests did not run:")."""
    found = []
    for m in re.finditer(r"^\s*\d+\s+-\s+(\S+)\s+\((Skipped|Disabled)\)\s*$", log, re.M):
        found.append(Skip(f"ctest:{m.group(1)}", m.group(2).lower()))
    return found


def _reason(report) -> str:
    if hasattr(report, "wasxfail"):
        return f"xfail: {report.wasxfail}" if report.wasxfail else "xfail"
    lr = report.longrepr
    text = lr[2] if isinstance(lr, tuple) and len(lr) == 3 else str(lr)
    return text.removeprefix("Skipped: ")


# ---- pytest plugin ------------------------------------------------------------------------
def pytest_addoption(parser):
    g = parser.getgroup("mas skip policy")
    g.addoption("--allowed-skips", default=str(DEFAULT_ALLOWED),
                help="allow-list of tests that may skip (default: tests/allowed_skips.txt)")
    g.addoption("--skip-report", default=None, help="write the skipped and unlisted tests as JSON")


class _Recorder:
    def __init__(self, config):
        self.config = config
        self.allowed = load_allowed(Path(config.getoption("allowed_skips")))
        self.skips: list[Skip] = []

    def pytest_runtest_logreport(self, report):
        if report.skipped or hasattr(report, "wasxfail"):   # skip, xfail, or xpass
            self.skips.append(Skip(report.nodeid, _reason(report)))

    def bad(self) -> list[Skip]:
        return unlisted(self.skips, self.allowed)

    def pytest_sessionfinish(self, session):
        bad = self.bad()
        path = self.config.getoption("skip_report")
        if path:
            Path(path).write_text(json.dumps({"skipped": [vars(s) for s in self.skips],
                                              "unlisted": [vars(s) for s in bad]}, indent=1))
        if bad and session.exitstatus in (0, 5):
            session.exitstatus = 1

    def pytest_terminal_summary(self, terminalreporter):
        bad = self.bad()
        if not bad:
            if self.skips:
                terminalreporter.write_line(f"skip policy: {len(self.skips)} skip(s), all listed in "
                                            f"{self.config.getoption('allowed_skips')}")
            return
        terminalreporter.section("unlisted skips (no silent skips)", red=True, bold=True)
        for s in bad:
            terminalreporter.write_line(f"UNLISTED SKIP {s.test}: {s.reason}")
        terminalreporter.write_line(f"{len(bad)} skipped test(s) not in {self.config.getoption('allowed_skips')}: "
                                    "build the missing component, or list the skip with its reason")


def pytest_configure(config):
    try:
        rec = _Recorder(config)
    except AllowListError as e:
        raise pytest.UsageError(str(e)) from None   # pytest exits 4 with the message
    config.pluginmanager.register(rec, "mas-skip-recorder")


# ---- command line (ctest) -------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("ctest", help="check the skipped tests of a ctest log")
    c.add_argument("log", type=Path)
    c.add_argument("--allowed", type=Path, default=DEFAULT_ALLOWED)
    args = ap.parse_args(argv)
    try:
        allowed = load_allowed(args.allowed)
    except AllowListError as e:
        print(e, file=sys.stderr)
        return 2
    skips = ctest_skips(args.log.read_text(errors="replace"))
    bad = unlisted(skips, allowed)
    for s in bad:
        print(f"UNLISTED SKIP {s.test}: {s.reason}")
    print(f"ctest skipped: {len(skips)}, unlisted: {len(bad)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
