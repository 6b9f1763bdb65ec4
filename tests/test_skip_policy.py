"""The no-silent-skips check itself: an unlisted skip (or xfail) fails a pytest run and the ctest
check, a listed one with its reason passes, and a malformed allow-list is refused by line."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import mas_skip_policy as policy

TESTS = Path(__file__).resolve().parent

# ctest 3.25's output for two skipped tests and a disabled one (as printed on this project's CI).
CTEST_LOG = """\
    Start 1: Codec.RoundTrip
1/4 Test #1: Codec.RoundTrip ..................   Passed    0.01 sec
    Start 2: Link.Multicast
2/4 Test #2: Link.Multicast ...................***Skipped   0.00 sec
    Start 3: Bus.Tls
3/4 Test #3: Bus.Tls ..........................***Skipped   0.00 sec
    Start 4: Old.Thing
4/4 Test #4: Old.Thing ........................***Not Run (Disabled)   0.00 sec

100% tests passed, 0 tests failed out of 3

The following tests did not run:
\t  2 - Link.Multicast (Skipped)
\t  3 - Bus.Tls (Skipped)
\t  4 - Old.Thing (Disabled)
"""

SAMPLE_TESTS = """\
import pytest

def test_runs():
    assert 1 + 1 == 2

def test_needs_a_component():
    pytest.skip("component X not built")

@pytest.mark.xfail(reason="known bug")
def test_known_bug():
    assert False
"""


def _pytest(tmp_path: Path, allowed: str, *extra: str) -> subprocess.CompletedProcess:
    (tmp_path / "test_sample.py").write_text(SAMPLE_TESTS)
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    (tmp_path / "allowed.txt").write_text(allowed)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-p", "mas_skip_policy",
                           "-c", str(tmp_path / "pytest.ini"), "--rootdir", str(tmp_path),
                           f"--allowed-skips={tmp_path / 'allowed.txt'}", *extra, str(tmp_path)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)


def test_an_unlisted_skip_fails_the_run_and_is_named(tmp_path):
    report = tmp_path / "skips.json"
    r = _pytest(tmp_path, "", f"--skip-report={report}")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "UNLISTED SKIP test_sample.py::test_needs_a_component: component X not built" in r.stdout
    assert "UNLISTED SKIP test_sample.py::test_known_bug: xfail: known bug" in r.stdout
    got = json.loads(report.read_text())
    assert {s["test"] for s in got["unlisted"]} == {"test_sample.py::test_needs_a_component",
                                                    "test_sample.py::test_known_bug"}
    assert got["skipped"] == got["unlisted"]


def test_listed_skips_pass_and_one_left_off_still_fails(tmp_path):
    listed = ("# comment\ntest_sample.py::test_needs_a_component | component X is optional here\n"
              "test_sample.py::test_known_* | tracked bug  # trailing comment\n")
    r = _pytest(tmp_path, listed)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2 skip(s), all listed" in r.stdout
    r = _pytest(tmp_path, "test_sample.py::test_known_bug | tracked bug\n")
    assert r.returncode == 1 and "UNLISTED SKIP test_sample.py::test_needs_a_component" in r.stdout


def test_a_listed_skip_needs_a_reason(tmp_path):
    r = _pytest(tmp_path, "test_sample.py::test_needs_a_component\n")
    assert r.returncode == 4
    assert "allowed.txt:1: expected '<test id> | <reason>'" in r.stderr
    p = tmp_path / "dup.txt"
    p.write_text("a | x\na | y\n")
    with pytest.raises(policy.AllowListError, match="dup.txt:2: 'a' is listed twice"):
        policy.load_allowed(p)


def test_ctest_skips_are_read_and_checked(tmp_path):
    assert policy.ctest_skips(CTEST_LOG) == [policy.Skip("ctest:Link.Multicast", "skipped"),
                                             policy.Skip("ctest:Bus.Tls", "skipped"),
                                             policy.Skip("ctest:Old.Thing", "disabled")]
    log = tmp_path / "ctest.log"
    log.write_text(CTEST_LOG)
    allowed = tmp_path / "allowed.txt"
    allowed.write_text("ctest:Link.* | no multicast on loopback\nctest:Old.Thing | retired\n")
    cmd = [sys.executable, str(TESTS / "mas_skip_policy.py"), "ctest", str(log), "--allowed", str(allowed)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "UNLISTED SKIP ctest:Bus.Tls: skipped" in r.stdout
    assert "ctest skipped: 3, unlisted: 1" in r.stdout
    allowed.write_text(allowed.read_text() + "ctest:Bus.Tls | no certificates\n")
    assert subprocess.run(cmd, capture_output=True, timeout=60).returncode == 0
    log.write_text("100% tests passed, 0 tests failed out of 3\n")
    assert policy.ctest_skips(log.read_text()) == []


def test_the_committed_allow_list_is_well_formed_and_gives_reasons():
    for test, reason in policy.load_allowed(policy.DEFAULT_ALLOWED).items():
        assert len(reason) > 10, test
