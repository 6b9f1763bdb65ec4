"""batch_sim.replay: a recorded bus whose agents decided as the controller does on the recorded
inputs replays as matching; one whose heading commands came from other inputs (here a peer
taken at the wrong place, as a convention that differs between the two ways would) does not."""
import math

import numpy as np
import pytest

from mas_components import require_module  # noqa: E402

ac = require_module("agent_core")

from batch_sim.mission import controller_params  # noqa: E402
from batch_sim.replay import main, replay  # noqa: E402
from mas_protocol import bus  # noqa: E402

T0 = 1000.0   # mission clock of the recording, s


def _map(seq: int, stamp: float) -> bus.MapMsg:
    occ = np.full((120, 240), 127, np.uint8)      # unexplored ...
    occ[:60, :] = 25                               # ... but the near half, explored free
    vis = np.zeros((120, 240), np.uint8)
    vis[:60, :] = 3
    return bus.MapMsg(seq, stamp, 120, 240, 1.0, 0.0, 0.0, 0, 0.25, seq, occ, vis)


def _record(path, headings):
    """A 2 s recording: one map a second, robot 1 at (40, 50) facing +z with robot 2 8 cm beside
    it, and robot 1's telemetry each 0.1 s from 0.15 s with heading_cmd = headings(step inputs)."""
    from mcap.writer import Writer
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        ch = {t: w.register_channel(topic=t, message_encoding="mas-bus-v1", schema_id=0)
              for t in ("mas/map", "mas/pose/1", "mas/pose/2", "mas/telemetry/1")}

        def put(topic, stamp, payload):
            w.add_message(ch[topic], log_time=int(stamp * 1e9), data=payload, publish_time=int(stamp * 1e9))

        for k in range(200):                      # poses at 100 Hz; robot 1 drives along +z
            t = T0 + 0.01 * k
            put("mas/pose/1", t, bus.Pose(1, k, t, t, 40.0, 50.0 + 0.02 * k, math.pi / 2, True).encode())
            put("mas/pose/2", t, bus.Pose(2, k, t, t, 48.0, 52.0, 0.3, True).encode())
            if k % 100 == 0:
                put("mas/map", t, _map(k // 100 + 1, t).encode())
            if k % 10 == 5 and k > 10:               # from the second step on: a map before its inputs
                own = ac.Pose2(40.0, 50.0 + 0.02 * (k - 8), math.pi / 2)     # the inputs 0.08 s earlier
                cmd = headings(own, ac.Pose2(48.0, 52.0, 0.3))
                put("mas/telemetry/1", t, bus.Telemetry(1, k, t, 0, 0, cmd, math.pi / 2, 200, 200, 1, 1, 0,
                                                        k, 0, 0, 0, 0, 0.0).encode())
        w.finish()


def _planner_heading(own, peer):
    p = controller_params({}, 120, 240, 1.0)
    pl = ac.PotentialPlanner(p.planner)
    m = _map(1, T0)
    pl.set_map(m.occupancy, m.visits, 1.0, 0.0, 0.0, 0)
    return pl.plan(own, [ac.Peer(2, peer, 100.0)]).heading


def test_agents_deciding_on_the_recorded_inputs_replay_as_matching(tmp_path, capsys):
    path = tmp_path / "bus.mcap"
    _record(path, _planner_heading)
    (r,) = replay(str(path))
    assert r.robot_id == 1 and r.planner_steps == 19 and r.matched == 19
    assert main([str(tmp_path)]) == 0
    assert "19 of 19 planner steps" in capsys.readouterr().out


def test_other_inputs_show_as_mismatches(tmp_path):
    # The agent's decisions placed its peer with x and z swapped: the peer term, strong at 8 cm,
    # then pushes another way and the replay says so.
    path = tmp_path / "bus.mcap"
    _record(path, lambda own, peer: _planner_heading(own, ac.Pose2(peer.z, peer.x, peer.heading)))
    (r,) = replay(str(path))
    assert r.planner_steps == 19 and r.matched == 0


def test_a_recording_without_maps_is_refused(tmp_path):
    from mcap.writer import Writer
    path = tmp_path / "bus.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        w.finish()
    with pytest.raises(ValueError, match="no map recorded"):
        replay(str(path))
