// Heading control rules: the thesis's bang-bang turn (Appendix C) and a proportional option.
#include "agent_host/control/heading_control.hpp"

#include <algorithm>
#include <cmath>

namespace agent_host::control {

std::string validate(const HeadingControlParams& p) {
  auto speed_ok = [](int v) { return v >= -kMaxWheelSpeed && v <= kMaxWheelSpeed; };
  if (!speed_ok(p.cruise) || !speed_ok(p.turn_outer) || !speed_ok(p.turn_inner))
    return "cruise and turn speeds must be within +-1000 steps/s";
  if (!std::isfinite(p.tolerance) || p.tolerance < 0 || p.tolerance >= kPi)
    return "tolerance must be in [0, pi) rad";
  if (!std::isfinite(p.kp) || p.kp < 0) return "kp must be >= 0";
  if (!(p.spin_above > 0 && p.spin_above <= kPi)) return "spin_above must be in (0, pi] rad";
  if (p.spin_speed < 0 || p.spin_speed > kMaxWheelSpeed) return "spin_speed must be in [0, 1000] steps/s";
  if (p.max_turn < 0 || p.max_turn > 2 * kMaxWheelSpeed) return "max_turn must be in [0, 2000]";
  if (p.max_speed <= 0 || p.max_speed > kMaxWheelSpeed) return "max_speed must be in (0, 1000]";
  return {};
}

double heading_error(double theta, double phi) { return wrap_angle(theta - phi); }

WheelSpeeds heading_control(double theta, double phi, const HeadingControlParams& p) {
  const double e = heading_error(theta, phi);
  if (!std::isfinite(theta) || !std::isfinite(phi)) return clamp_speeds(0, 0);
  if (p.mode == HeadingMode::kBangBang) {
    if (std::fabs(e) <= p.tolerance) return clamp_speeds(p.cruise, p.cruise, p.max_speed);
    if (std::fabs(e) > p.spin_above)
      return e > 0 ? clamp_speeds(-p.spin_speed, p.spin_speed, p.max_speed)
                   : clamp_speeds(p.spin_speed, -p.spin_speed, p.max_speed);
    if (e > 0) return clamp_speeds(p.turn_inner, p.turn_outer, p.max_speed);  // turn left
    return clamp_speeds(p.turn_outer, p.turn_inner, p.max_speed);             // turn right
  }
  const double u = std::clamp(p.kp * e, -double(p.max_turn), double(p.max_turn));
  const double c = p.slow_when_off ? p.cruise * std::max(std::cos(e), 0.0) : p.cruise;
  return clamp_speeds(c - u, c + u, p.max_speed);
}

}  // namespace agent_host::control
