"""Camera renderer: perspective view, object colours, window geometry, wire byte order."""
import math

import numpy as np

from hil_stub.sensors.camera import Camera, to_wire
from hil_stub.sensors.scene import Scene
from hil_stub.world import model as m


def scene_with_target(x=60.0, z=100.0, colour=(25, 25, 25), hfov_deg=56.0):
    """The geometry tests use a wide 56 deg lens (not the thesis-calibrated default)."""
    w = m.World(cylinders=[m.Cylinder((x, z), 6.5, 10.0, colour)])
    w.camera.hfov = math.radians(hfov_deg)
    return w, Camera(w, Scene(w))


def dark_columns(img):
    return np.nonzero((img.mean(axis=2) < 40).any(axis=0))[0]


def test_target_in_view_is_dark_and_centred():
    w, cam = scene_with_target()
    img = cam.render(60, 70, math.pi / 2, [], 40, 40, 8, -1, -1)
    cols = dark_columns(img)
    assert len(cols) >= 8 and abs(cols.mean() - 19.5) < 1.0
    # Nearer targets look wider (perspective).
    near = dark_columns(cam.render(60, 85, math.pi / 2, [], 40, 40, 8, -1, -1))
    assert len(near) > len(cols)


def test_target_left_of_heading_appears_on_the_left_and_out_of_view_disappears():
    w, cam = scene_with_target()
    left = dark_columns(cam.render(60, 70, math.pi / 2 - math.radians(8), [], 40, 40, 8, -1, -1))
    assert left.mean() < 15
    assert len(dark_columns(cam.render(60, 70, 0.0, [], 40, 40, 8, -1, -1))) == 0


def test_field_of_view_of_the_zoom8_window():
    # 56 deg for 640 px -> a 320 px window spans 2*atan(tan(28 deg)/2) ~ 29.9 deg
    w, cam = scene_with_target()
    edge = math.degrees(math.atan(math.tan(math.radians(28)) / 2))
    inside = 30.0 * math.tan(math.radians(edge - 3))    # just inside the right edge
    cols = dark_columns(cam.render(30.0, 100 + inside, 0.0, [], 40, 40, 8, -1, -1))
    assert len(cols) and cols.mean() > 32 and cols.max() == 39
    outside = 30.0 * math.tan(math.radians(edge + 8))
    assert len(dark_columns(cam.render(30.0, 100 + outside, 0.0, [], 40, 40, 8, -1, -1))) == 0


def test_floor_below_horizon_background_above_and_yellow_stays_yellow():
    w, cam = scene_with_target(colour=(230, 200, 30))
    img = cam.render(60, 80, math.pi / 2, [], 40, 40, 8, -1, -1).astype(int)
    mid = img[20:24, 18:22].reshape(-1, 3).mean(axis=0)
    assert mid[0] > 150 and mid[2] < 60
    assert img[39, 0].tolist() != list(w.arena.background)


def test_wire_formats():
    rgb = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255]]], np.uint8)
    assert to_wire(rgb, 1) == bytes([0xF8, 0x00, 0x07, 0xE0, 0x00, 0x1F])
    assert to_wire(np.full((2, 3, 3), 100, np.uint8), 0) == bytes([100] * 6)
    w, cam = scene_with_target()
    assert len(cam.frame_bytes(60, 70, 1.0, [(60, 90, (0, 200, 0))], 1, 40, 40, 8, -1, -1)) == 3200
    assert len(cam.frame_bytes(60, 70, 1.0, [], 0, 80, 60, 4, -1, -1)) == 4800


def test_hfov_22_reproduces_the_thesis_range_fit():
    # Appendix C: range_cm = 0.1133 w^2 - 7.9037 w + 177.9 (w = blob width px), + 6 cm radii.
    w = m.World(camera=m.CameraModel(hfov=math.radians(22), noise=0),
                cylinders=[m.Cylinder((60, 150), 6.5, 10.0, (25, 25, 25))])
    cam = Camera(w, Scene(w))
    for wpx in (12, 20, 30):
        rng = 0.1133 * wpx ** 2 - 7.9037 * wpx + 177.9
        img = cam.render(60, 150 - (rng + 6), math.pi / 2, [], 40, 40, 8, -1, -1)
        assert abs(len(dark_columns(img)) - wpx) <= 2
