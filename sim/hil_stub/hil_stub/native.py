"""The native world (sim/hil_stub/native, module `hil_world`) built from a world model, and the
small adapters that let the stub's Python side (ptys, bootloader, mocap, control socket) use
it: a robot's body pose and its link are views onto the native state.

The Python models in physics/, sensors/ and robot/link.py are the reference implementation:
tests compare the two (tests/test_native_world.py) and `Stub(world_impl="python")` still
runs on them."""
from __future__ import annotations

from .robot.link import LinkStats
from .world import model as m

try:
    import hil_world
except ImportError as e:     # a missing build product is an error, never a silent fallback
    raise ImportError(
        "the HIL's native world (hil_world) is not built: run scripts/setup "
        f"(it is built into the CMake build's python/ folder) [{e}]") from e

from .sensors.scene import Scene


def build(world: m.World) -> "hil_world.World":
    """A native World holding the world's solids and sensor models (no robots yet)."""
    w = hil_world.World(world.physics.dt, world.physics.robot_radius, max(1, round(world.physics.dt / 100e-6)))
    s = Scene(world)           # the same solids, in the same order, as the reference models
    for k in range(s.n_boxes):
        w.add_box(s.bx[k], s.bz[k], s.bc[k], s.bs[k], s.bhx[k], s.bhz[k], s.height[k],
                  s.colour[k].tolist(), s.reflect[k])
    for k in range(len(s.cx)):
        p = s.n_boxes + k
        w.add_circle(s.cx[k], s.cz[k], s.cr[k], s.height[p], s.colour[p].tolist(), s.reflect[p])
    ir = world.ir
    w.set_ir(ir.noise, ir.noise_near, ir.ambient, ir.ambient_noise, ir.rays, ir.aperture, ir.fade_to, ir.rate_hz)
    cam, a = world.camera, world.arena
    w.set_camera(cam.hfov, cam.height, cam.noise, cam.robot_height, list(a.floor_colour), a.checker,
                 list(a.checker_colour), list(a.background))
    return w


def link_rate(world: m.World) -> float:
    return world.link.baud / world.link.bits_per_byte


class NativeBody:
    """Body-like view (x, z cm, phi rad) of robot `i` in a native world."""
    __slots__ = ("_w", "_i")

    def __init__(self, w, i: int):
        self._w, self._i = w, i

    def _get(self, k):
        return self._w.pose(self._i)[k]

    def _set(self, k, v):
        p = list(self._w.pose(self._i))
        p[k] = float(v)
        self._w.set_pose(self._i, *p)

    x = property(lambda self: self._get(0), lambda self, v: self._set(0, v))
    z = property(lambda self: self._get(1), lambda self, v: self._set(1, v))
    phi = property(lambda self: self._get(2), lambda self, v: self._set(2, v))


class Pose:
    """A snapshot of one robot's pose: x, z cm, phi rad."""
    __slots__ = ("x", "z", "phi")

    def __init__(self, x: float, z: float, phi: float):
        self.x, self.z, self.phi = x, z, phi


def poses(w) -> list[Pose]:
    """A snapshot of every robot's pose (mocap samples read this once per frame)."""
    return [Pose(*p) for p in w.poses()]


class NativeLink:
    """The robot.link.Link interface the stub's pty I/O uses, over the native link of robot i."""

    def __init__(self, w, i: int, faults: m.Faults):
        self._w, self._i = w, i
        self.faults = faults
        self.push_faults()

    def push_faults(self) -> None:
        f = self.faults
        self._w.set_faults(self._i, float(f.corrupt_rate), float(f.drop_rate), float(f.latency_ms),
                           f.direction, bool(f.frozen))

    def from_host(self, data: bytes, t: float) -> None:
        self._w.from_host(self._i, data, t)

    def to_host(self, t: float) -> bytes:
        return self._w.to_host(self._i, t)

    def clear(self) -> None:
        self._w.link_clear(self._i)

    @property
    def stats(self) -> LinkStats:
        return LinkStats(**self._w.link_stats(self._i))
