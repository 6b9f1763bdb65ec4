"""The build products the tests need, imported with an error that names the missing component
and how to build it (never a skip: a set-up that lost a component must not stay green)."""
from __future__ import annotations

import importlib

import pytest

HINTS = {
    "agent_core": "the agent_core Python bindings (pybind11; CMake target agent_core, output "
                  "$MAS_BUILD/python): run scripts/setup",
}


def require_module(name: str):
    """Import `name` or fail (at collection or in a fixture) with the component named."""
    try:
        return importlib.import_module(name)
    except ImportError as e:
        hint = HINTS.get(name, "run scripts/setup")
        pytest.fail(f"missing component: {hint} (import {name}: {e})", pytrace=False)
