// Helpers of the shared value types: angle wrapping and wheel-speed clamping.
#include "agent_host/control/types.hpp"

#include <algorithm>
#include <cmath>

namespace agent_host::control {

double wrap_angle(double a) {
  if (!std::isfinite(a)) return 0.0;
  double w = std::fmod(a + kPi, 2.0 * kPi);
  if (w < 0) w += 2.0 * kPi;
  w -= kPi;
  return w >= kPi ? -kPi : w;
}

WheelSpeeds clamp_speeds(double left, double right, int limit) {
  const double lim = std::clamp(limit, 0, kMaxWheelSpeed);
  auto one = [lim](double v) {
    if (!std::isfinite(v)) return std::int16_t{0};  // NaN must never reach a motor
    return static_cast<std::int16_t>(std::lround(std::clamp(v, -lim, lim)));
  };
  return {one(left), one(right)};
}

}  // namespace agent_host::control
