"""The simulated camera (default lens) and the agent host's detector (thesis calibration) agree:
a dark cylinder rendered at a known distance is detected at that range and bearing."""
import math

import pytest

from mas_components import require_module  # noqa: E402

ac = require_module("agent_core")

from hil_stub.sensors.camera import Camera  # noqa: E402
from hil_stub.sensors.scene import Scene  # noqa: E402
from hil_stub.world import model as m  # noqa: E402


@pytest.mark.parametrize("dist", [50.0, 60.0, 75.0])
def test_detected_range_matches_rendered_distance(dist):
    w = m.World(cylinders=[m.Cylinder((60.0, 100.0))])     # default target and lens
    w.camera.noise = 0
    cam = Camera(w, Scene(w))
    # Robot centre `dist` cm below the cylinder centre, facing it (+z).
    img = cam.render(60.0, 100.0 - dist, math.pi / 2, [], 40, 40, 8, -1, -1)
    targets = ac.detect_targets(img, ac.DetectorParams()).targets
    assert len(targets) == 1
    t = targets[0]
    # The detector reports the centre range (thesis: fit range + 6 cm of radii).
    assert t.centre_range_cm == pytest.approx(dist, rel=0.10)
    assert abs(t.bearing) < math.radians(3)
