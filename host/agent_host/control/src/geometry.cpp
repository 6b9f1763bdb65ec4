// e-puck sensor geometry: IR headings, ray end points (eq. 2-9, 2-10) and the IR calibration.
#include "agent_host/control/geometry.hpp"

#include <cmath>

namespace agent_host::control {

namespace {
// Webots E-puckDistanceSensor lookup table: distance from the sensor (cm) -> reading.
constexpr std::array<double, 10> kCalDist = {0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0};
constexpr std::array<double, 10> kCalValue = {4095, 2133, 1466, 601, 384, 235, 158, 120, 104, 67};
}  // namespace

double ir_heading_rad(int sensor) {
  if (sensor < 0 || sensor >= kNumIr) return 0.0;
  return kIrHeadingDeg[static_cast<std::size_t>(sensor)] * kPi / 180.0;
}

Vec2 ray_point(const Pose2& pose, double theta, double beta) {
  const double a = theta + pose.heading;
  return {pose.x + beta * std::cos(a), pose.z + beta * std::sin(a)};
}

double ir_distance_cm(double value) {
  if (!(value < kCalValue.front())) return 0.0;
  if (value <= kCalValue.back()) return kCalDist.back();
  for (std::size_t k = 1; k < kCalValue.size(); ++k) {
    if (value >= kCalValue[k]) {  // table is decreasing in value
      const double t = (kCalValue[k - 1] - value) / (kCalValue[k - 1] - kCalValue[k]);
      return kCalDist[k - 1] + t * (kCalDist[k] - kCalDist[k - 1]);
    }
  }
  return kCalDist.back();
}

double ir_beta_cm(double threshold) { return kIrRadiusCm + ir_distance_cm(threshold); }

}  // namespace agent_host::control
