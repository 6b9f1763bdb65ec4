"""Root conftest: the no-silent-skips policy (tests/mas_skip_policy.py) for every pytest run in
this repository, and tests/ on the import path for the shared test helpers (mas_*.py)."""
import sys
from pathlib import Path

_tests = str(Path(__file__).resolve().parent / "tests")
if _tests not in sys.path:
    sys.path.append(_tests)

pytest_plugins = ["mas_skip_policy"]
