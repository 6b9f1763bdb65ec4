"""The simulated world as plain data: arena, walls, boxes, cylinders, robots and error models.

Units (protocol/frames.md): centimetres and radians inside the program; world files give angles
in degrees for readability and the loader converts. Colours are sRGB byte triples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

Colour = tuple[int, int, int]


@dataclass
class Arena:
    width: float = 120.0          # cm along x, > 0
    length: float = 240.0         # cm along z, > 0
    wall_height: float = 10.0     # cm, boundary walls
    wall_thickness: float = 1.0   # cm, drawn outside [0, width] x [0, length]
    wall_colour: Colour = (210, 205, 195)
    floor_colour: Colour = (190, 190, 185)
    checker: float = 10.0         # cm side of the floor checkerboard, 0 = plain floor
    checker_colour: Colour = (150, 185, 150)
    background: Colour = (120, 120, 125)  # what the camera sees above the walls


@dataclass
class Wall:
    """A straight wall segment a -> b (cm), `thickness` wide, standing on the floor."""
    a: tuple[float, float]
    b: tuple[float, float]
    thickness: float = 1.0
    height: float = 10.0
    colour: Colour = (210, 205, 195)
    reflectivity: float = 1.0     # IR gain, 0..2


@dataclass
class Box:
    """Convex obstacle: `size` = (extent along its own x, along its own z) in cm,
    rotated by `rotation` rad counter-clockwise (seen from above) about its centre."""
    centre: tuple[float, float]
    size: tuple[float, float] = (11.0, 18.0)
    rotation: float = 0.0
    height: float = 7.0
    colour: Colour = (235, 235, 230)
    reflectivity: float = 1.0

    def corners(self) -> list[tuple[float, float]]:
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        hx, hz = self.size[0] / 2, self.size[1] / 2
        out = []
        for ux, uz in ((hx, hz), (-hx, hz), (-hx, -hz), (hx, -hz)):
            out.append((self.centre[0] + c * ux - s * uz, self.centre[1] + s * ux + c * uz))
        return out

    @property
    def bound_radius(self) -> float:
        return math.hypot(self.size[0], self.size[1]) / 2


@dataclass
class Cylinder:
    """Vertical cylinder (the thesis's targets)."""
    centre: tuple[float, float]
    diameter: float = 6.5
    # 5 cm: the whole target fits in the camera's view from 31 cm (lens at 3 cm) on, which the
    # thesis's detector needs (it clears blobs touching the image border).
    height: float = 5.0
    colour: Colour = (25, 25, 25)
    reflectivity: float = 0.6


@dataclass
class Odometry:
    """Systematic odometry error, thesis eq. 2-7 and 2-8: the executed motion is
    v = (dR vR + dL vL) / 2, w = (dR vR - dL vL) / (dB B). 1.0 = no error."""
    dR: float = 1.0
    dL: float = 1.0
    dB: float = 1.0
    wheel_mismatch: float = 0.0   # std of an extra per-robot factor on each wheel (seeded)


@dataclass
class Faults:
    """Link and robot faults (see faults.py). Rates are probabilities per byte (0..1)."""
    corrupt_rate: float = 0.0
    drop_rate: float = 0.0
    latency_ms: float = 0.0       # added one-way delay, sim ms, >= 0
    direction: str = "both"       # "tx" (robot -> host), "rx" (host -> robot) or "both"
    frozen: bool = False          # the robot stops responding (firmware and motors halt)


@dataclass
class Robot:
    id: int                        # 1..65534, the bus robot_id
    name: str                      # mocap rigid-body / VRPN tracker name
    start: tuple[float, float, float]  # x cm, z cm, heading rad
    odometry: Odometry | None = None   # overrides World.odometry
    faults: Faults | None = None       # overrides World.faults
    selector: int = 3
    colour: Colour = (60, 150, 60)     # e-puck body as seen by other cameras
    link_profile: str | None = None    # overrides World.link.profile for this robot
    # How the camera sensor is mounted (firmware hal.h EPK_CAM_*): 0 upright (most fleets),
    # 1 turned +90, 2 turned -90, 3 upside down. Frames are rendered as that sensor delivers
    # them and the firmware reports it (streaming info packet).
    camera_orientation: int = 0
    # This robot's own differences from the model (not the host's calibration of them, which is
    # the agent's [ir] and [wheel] settings): a per-sensor bias added to what each IR sensor
    # reflects, as an uncalibrated sensor reads in open space (K removes it), ADC counts 0..4095.
    # Its wheels' own factors are `odometry` (dL, dR).
    ir_offsets: tuple[int, int, int, int, int, int, int, int] = (0, 0, 0, 0, 0, 0, 0, 0)
    # ... and each sensor's own sensitivity: what it reflects is multiplied by this (0..4), so one
    # robot's sensor sees a wall at 3 cm above or below the 235 its host assumes (measure the
    # threshold per robot: the agent's avoidance.thresholds).
    ir_gains: tuple[float, float, float, float, float, float, float, float] = (1.0,) * 8
    # Settings of this robot's agent host in `epuck-mas sim` (any agent configuration key, as
    # {section = {key = value}}), applied over --agent-config; checked by the agent host.
    agent: dict | None = None


@dataclass
class IrModel:
    noise: float = 0.10           # relative std of the reflected amount at the far end of the range
    noise_near: float = 0.02      # relative std at contact; interpolated linearly with distance
    ambient: float = 3800.0       # ADC counts read with the LED off (12-bit)
    ambient_noise: float = 4.0    # std of the ambient reading, ADC counts
    rays: int = 5                 # rays per sensor, spread over the aperture
    aperture: float = math.radians(30.0)  # full cone angle
    fade_to: float = 10.0         # cm: the table's 7 cm value fades linearly to 0 here
    rate_hz: float = 64.0         # how often the readings are refreshed (the e-puck samples at 64 Hz)


@dataclass
class CameraModel:
    hfov: float = math.radians(22.0)  # full 640 px sensor; 22 deg matches the thesis range fit (README)
    height: float = 3.0           # cm above the floor
    noise: float = 2.0            # std of additive pixel noise, 8-bit levels
    robot_height: float = 5.0     # cm, other e-pucks as seen by the camera


@dataclass
class Mocap:
    rate_hz: float = 100.0        # sim Hz
    position_noise: float = 0.0   # std, mm
    heading_noise: float = 0.0    # std, rad
    latency_ms: float = 0.0       # sim ms between the pose and its report
    dropout_rate: float = 0.0     # dropouts per sim minute per body (Poisson)
    dropout_duration: tuple[float, float] = (0.5, 2.0)  # sim s, uniform range
    marker_height: float = 0.05   # m, reported y


@dataclass
class Link:
    baud: int = 115200
    bits_per_byte: int = 10       # 8N1
    boot_window: float = 1.1      # sim s the bootloader waits for 0xC1 after a reset
    byte_timeout: float = 1.1     # sim s per-byte timeout inside the bootloader
    # What lies between the UART and the host: "bluetooth" (the e-puck's SPP radio, default),
    # "ideal" (a bare wire) or a profile file measured on a robot (robot/profiles.py).
    profile: str = "bluetooth"


@dataclass
class Physics:
    dt: float = 0.001             # sim s per physics step, independent of any control rate
    robot_radius: float = 3.5     # cm


@dataclass
class World:
    arena: Arena = field(default_factory=Arena)
    walls: list[Wall] = field(default_factory=list)
    boxes: list[Box] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    robots: list[Robot] = field(default_factory=list)
    ir: IrModel = field(default_factory=IrModel)
    camera: CameraModel = field(default_factory=CameraModel)
    odometry: Odometry = field(default_factory=Odometry)
    mocap: Mocap = field(default_factory=Mocap)
    faults: Faults = field(default_factory=Faults)
    link: Link = field(default_factory=Link)
    physics: Physics = field(default_factory=Physics)

    def boundary_walls(self) -> list[Wall]:
        """The four arena walls, their inner faces on the arena edges."""
        a = self.arena
        t = a.wall_thickness
        h = t / 2
        spec = [((-t, -h), (a.width + t, -h)), ((-t, a.length + h), (a.width + t, a.length + h)),
                ((-h, -t), (-h, a.length + t)), ((a.width + h, -t), (a.width + h, a.length + t))]
        return [Wall(p, q, t, a.wall_height, a.wall_colour) for p, q in spec]

    def all_walls(self) -> list[Wall]:
        return self.boundary_walls() + list(self.walls)
