// Braitenberg avoidance and proximity hit cells (thesis eq. 2-9..2-11, Table 1, Appendix C).
#include "agent_host/control/braitenberg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "agent_host/control/geometry.hpp"

namespace agent_host::control {

unsigned obstacle_mask(const IrReadings& ir, const BraitenbergParams& p, double ratio) {
  unsigned mask = 0;
  for (int k = 0; k < kNumIr; ++k) {
    if (ir[k] > p.thresholds[k] * ratio) mask |= 1u << k;
  }
  return mask;
}

WheelSpeeds braitenberg_speeds(const IrReadings& ir, const BraitenbergParams& p, double ratio) {
  const unsigned mask = obstacle_mask(ir, p, ratio);
  double left = p.base.left;
  double right = p.base.right;
  for (int k = 0; k < kNumIr; ++k) {
    if (p.inputs == BraitenbergInputs::kOverThreshold && !(mask & (1u << k))) continue;
    // MATLAB int16() rounds half away from zero, which std::round also does.
    left += std::round(ir[k] * p.weights[0][k]);
    right += std::round(ir[k] * p.weights[1][k]);
  }
  const int lo = std::max(std::min(p.clamp_min, p.clamp_max), -kMaxWheelSpeed);
  const int hi = std::min(std::max(p.clamp_min, p.clamp_max), kMaxWheelSpeed);
  return clamp_speeds(std::clamp(left, double(lo), double(hi)),
                      std::clamp(right, double(lo), double(hi)));
}

WheelSpeeds avoidance_speeds(const IrReadings& ir, const BraitenbergParams& p, double ratio, int turn_speed,
                             int min_diff) {
  WheelSpeeds w = braitenberg_speeds(ir, p, ratio);
  const unsigned mask = obstacle_mask(ir, p, ratio);
  if (turn_speed > 0 && (mask & 0x81u) != 0 && std::abs(w.left - w.right) < min_diff) {
    const int right = ir[0] + ir[1] + ir[2] + ir[3];
    const int left = ir[4] + ir[5] + ir[6] + ir[7];
    w = left > right ? clamp_speeds(turn_speed, -turn_speed) : clamp_speeds(-turn_speed, turn_speed);
  }
  return w;
}

std::vector<ProximityHit> proximity_hits(const Pose2& pose, unsigned mask,
                                         const BraitenbergParams& p, const MapView& grid) {
  std::vector<ProximityHit> hits;
  for (int k = 0; k < kNumIr; ++k) {
    if (!(mask & (1u << k))) continue;
    const Vec2 end = ray_point(pose, ir_heading_rad(k), p.beta_cm[k]);
    ProximityHit h;
    if (!grid.cell_of(end.x, end.z, h.row, h.col)) continue;
    h.sensor = k;
    h.x = grid.centre_x(h.row);
    h.z = grid.centre_z(h.col);
    hits.push_back(h);
  }
  return hits;
}

}  // namespace agent_host::control
