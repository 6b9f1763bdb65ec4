// Small value types shared by the controller library, with their units and ranges.
// Frame and units follow protocol/frames.md: arena frame in cm, heading in rad from +x toward +z.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace agent_host::control {

inline constexpr double kPi = 3.14159265358979323846;

// Wraps an angle to [-pi, pi) rad.
double wrap_angle(double a);

// A planar vector in the arena frame (x, z), units given by the user of the type.
struct Vec2 {
  double x = 0.0;
  double z = 0.0;
};

// Robot pose in the arena frame. x, z in cm (the arena spans [0, width) x [0, length));
// heading in rad, measured from +x toward +z (forward = (cos heading, sin heading)); any finite
// value is accepted, consumers wrap it.
struct Pose2 {
  double x = 0.0;
  double z = 0.0;
  double heading = 0.0;
};

// Wheel speed command in e-puck steps/s (1000 steps = one wheel revolution, about 12.9 cm).
// The firmware accepts -1000..1000; every output of this library is clamped to that range.
struct WheelSpeeds {
  std::int16_t left = 0;
  std::int16_t right = 0;
  friend bool operator==(const WheelSpeeds& a, const WheelSpeeds& b) {
    return a.left == b.left && a.right == b.right;
  }
  friend bool operator!=(const WheelSpeeds& a, const WheelSpeeds& b) { return !(a == b); }
};

inline constexpr int kMaxWheelSpeed = 1000;  // steps/s, e-puck firmware limit

// Clamps each wheel to [-limit, limit] with limit itself clamped to [0, kMaxWheelSpeed].
WheelSpeeds clamp_speeds(double left, double right, int limit = kMaxWheelSpeed);

// The 8 IR proximity readings, ps0..ps7 in e-puck order (see frames.md for their headings).
// Values are calibrated reflected-light counts, 0..4095 (stock Webots firmware can report
// small negative values: they are used as given).
inline constexpr int kNumIr = 8;
using IrReadings = std::array<int, kNumIr>;

// Another robot as seen by this one: pose (cm, rad) and its charge Q_j (eq. 4-9, > 0 repels).
struct Peer {
  int robot_id = 0;
  Pose2 pose;
  double charge = 100.0;
};

}  // namespace agent_host::control
