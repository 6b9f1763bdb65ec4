import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from e2e_helpers import agent_binary  # noqa: E402


@pytest.fixture
def mas_env():
    if not os.access(agent_binary(), os.X_OK):
        pytest.fail(f"agent host not built at {agent_binary()}: run scripts/setup")
    env = dict(os.environ)
    env.pop("MAS_TIME_ORIGIN", None)
    return env
