import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from netns_mission import SpreadMission, agent_binary  # noqa: E402
from netns_net import Net, NetnsUnavailable, probe  # noqa: E402


@pytest.fixture
def spread(tmp_path):
    """Factory of SpreadMission on fresh namespaces; everything is stopped and removed after the
    test, whatever happened (processes by their own ids, then the namespaces)."""
    if not os.access(agent_binary(), os.X_OK):
        pytest.fail(f"agent host not built at {agent_binary()}: run scripts/setup")
    try:
        probe()
    except NetnsUnavailable as e:
        pytest.skip(f"network namespaces unavailable: {e}")
    made: list[tuple[Net, SpreadMission]] = []

    def make(**kw) -> SpreadMission:
        net = Net()
        m = SpreadMission(net, tmp_path / f"run{len(made)}", **kw)
        made.append((net, m))
        return m.start()

    yield make
    for net, m in made:
        try:
            m.stop()
        finally:
            net.close()
