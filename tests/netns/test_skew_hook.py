"""The test hook MAS_CLOCK_SKEW_S of the agent host (docs/multi-machine.md): a value that is not
a number of seconds is a usage error naming the variable, before anything starts."""
import os
import subprocess

from netns_mission import agent_binary


def test_a_malformed_clock_skew_is_a_usage_error(tmp_path):
    assert os.access(agent_binary(), os.X_OK), f"agent host not built at {agent_binary()}: run scripts/setup"
    env = {**os.environ, "MAS_CLOCK_SKEW_S": "2.5s"}
    r = subprocess.run([agent_binary(), "--robot-id", "1", "--device", str(tmp_path / "none")], env=env,
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert "MAS_CLOCK_SKEW_S must be a number of seconds, got '2.5s'" in r.stderr
