"""Fixtures for the HIL stub tests: import paths and a running stub per test. Without the firmware
host library the tests that need it fail with an error naming it (never a skip)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

_here = Path(__file__).resolve()
_repo = _here.parents[3]
for _p in (_here.parent, _here.parents[1], _repo / "protocol" / "python"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from hil_stub.robot.firmware import FirmwareMissing, load_library  # noqa: E402


@pytest.fixture
def firmware():
    try:
        return load_library()
    except FirmwareMissing as e:
        pytest.fail(f"missing component: the firmware host library (make -C firmware/epuck_dspic "
                    f"hostlib, or run scripts/setup): {e}", pytrace=False)


@pytest.fixture
def make_stub(firmware, tmp_path):
    """make_stub(**Stub kwargs) -> started Stub; stopped after the test."""
    from hil_stub.stub import Stub
    made = []

    def make(**kw):
        kw.setdefault("robots", 1)
        kw.setdefault("time_scale", 1.0)
        kw.setdefault("boot_window", 0.05)
        kw.setdefault("vrpn_port", None)
        kw.setdefault("run_dir", tmp_path / "run")
        st = Stub(**kw).start()
        made.append(st)
        return st

    yield make
    for st in made:
        st.stop()
