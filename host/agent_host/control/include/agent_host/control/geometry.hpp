// e-puck body geometry and sensor rays in the arena frame (protocol/frames.md): IR headings,
// the proximity hit point of eq. 2-9/2-10, and the IR calibration curve used to pick beta.
#pragma once

#include <array>

#include "agent_host/control/types.hpp"

namespace agent_host::control {

// IR sensor headings theta_p from the forward axis, positive to the robot's left, in degrees
// (frames.md table: Webots calibration geometry; the thesis rounds to +-16, 45, 90, 150).
inline constexpr std::array<double, kNumIr> kIrHeadingDeg = {-17.0, -46.0, -90.0, -151.0,
                                                              151.0,  90.0,  46.0,  17.0};
inline constexpr double kIrRadiusCm = 3.5;      // sensors sit on this radius from the centre
inline constexpr double kBodyRadiusCm = 3.5;    // 7.0 cm disc
inline constexpr double kAxleCm = 5.3;          // wheel separation
inline constexpr double kCmPerStep = 0.01288;   // 4.1 cm wheel, 1000 steps per revolution

double ir_heading_rad(int sensor);

// Point seen by a ray of length beta (cm, from the robot centre) along body angle theta (rad):
// (x + beta cos(theta + phi), z + beta sin(theta + phi)), eq. 2-9/2-10.
Vec2 ray_point(const Pose2& pose, double theta, double beta);

// Distance (cm, from the sensor face) at which an IR sensor reads `value`, by linear
// interpolation of the Webots calibration table (0 cm -> 4095 ... 7 cm -> 67); values at or
// below 67 give 7 cm, at or above 4095 give 0.
double ir_distance_cm(double value);

// Beta for a threshold: sensor radius plus the calibrated distance at that reading.
double ir_beta_cm(double threshold);

}  // namespace agent_host::control
