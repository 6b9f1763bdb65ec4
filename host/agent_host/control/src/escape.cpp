// Escape behaviours: IR wall following on one side, or a random walk away from the trap.
#include "agent_host/control/escape.hpp"

#include <algorithm>
#include <cmath>

namespace agent_host::control {

const char* to_string(EscapeKind k) {
  return k == EscapeKind::kRandomWalk ? "random_walk" : "wall_follow";
}

std::string validate(const EscapeParams& p) {
  if (p.kind != EscapeKind::kWallFollow && p.kind != EscapeKind::kRandomWalk) return "kind must be wall_follow or random_walk";
  if (p.speed <= 0 || p.speed > kMaxWheelSpeed) return "speed must be in 1..1000";
  if (!std::isfinite(p.min_duration_s) || !std::isfinite(p.max_duration_s) || p.min_duration_s < 0 ||
      p.max_duration_s <= 0 || p.min_duration_s > p.max_duration_s)
    return "durations must satisfy 0 <= min_duration_s <= max_duration_s, max_duration_s > 0";
  if (!(p.exit_angle >= 0 && p.exit_angle <= kPi)) return "exit_angle must be in [0, pi]";
  if (!std::isfinite(p.repeat_radius_cm) || p.repeat_radius_cm < 0) return "repeat_radius_cm must be >= 0";
  if (!(p.follow_low_ratio > 0 && p.follow_low_ratio <= p.follow_high_ratio && std::isfinite(p.follow_high_ratio)))
    return "follow ratios must satisfy 0 < follow_low_ratio <= follow_high_ratio";
  return {};
}

void Escape::start(double t, const Pose2& pose, const IrReadings& ir, double planner_heading, bool have_heading,
                   const EscapeParams& p, const BraitenbergParams& av, int repeats) {
  active_ = true;
  t0_ = t;
  const double scale = std::ldexp(1.0, std::min(repeats, 8));
  min_s_ = std::min(p.min_duration_s * scale, p.max_duration_s);
  until_ = t + p.max_duration_s;
  if (p.kind == EscapeKind::kRandomWalk) {
    std::uniform_real_distribution<double> turn(-kPi / 2, kPi / 2), dur(p.min_duration_s, p.max_duration_s);
    walk_heading_ = wrap_angle(pose.heading + kPi + turn(rng_));
    until_ = t + dur(rng_);
    return;
  }
  if (repeats > 0) {
    side_ = -last_side_;
  } else {
    const int right = ir[0] + ir[1] + ir[2], left = ir[7] + ir[6] + ir[5];
    const bool front = ir[0] > av.thresholds[0] || ir[7] > av.thresholds[7];
    if ((front || right == left) && have_heading)
      side_ = heading_error(planner_heading, pose.heading) >= 0 ? 1 : -1;  // travel toward theta's side
    else
      side_ = right >= left ? 1 : -1;
  }
  last_side_ = side_;
}

WheelSpeeds Escape::follow(const IrReadings& ir, const EscapeParams& p, const BraitenbergParams& av) const {
  const bool right = side_ > 0;
  const int f = right ? 0 : 7, of = right ? 7 : 0, d = right ? 1 : 6, s = right ? 2 : 5;
  const double v = p.speed;
  auto th = [&](int k) { return static_cast<double>(av.thresholds[static_cast<std::size_t>(k)]); };
  // (inner, outer) for a turn away from the wall; the mirror for a turn toward it.
  auto away = [&](double inner, double outer) {
    return right ? clamp_speeds(inner, outer) : clamp_speeds(outer, inner);
  };
  if (ir[f] > th(f) || ir[of] > th(of)) return away(-v, v);                      // blocked: turn on the spot
  if (ir[d] > th(d)) return away(0.3 * v, v);                                    // corner ahead
  if (ir[s] > p.follow_high_ratio * th(s)) return away(0.7 * v, v);              // too close
  if (ir[s] < p.follow_low_ratio * th(s) && ir[d] < p.follow_low_ratio * th(d))  // lost it: arc round
    return away(v, 0.4 * v);
  return clamp_speeds(v, v);
}

bool Escape::step(double t, const Pose2& pose, const IrReadings& ir, double planner_heading, bool have_heading,
                  const EscapeParams& p, const BraitenbergParams& av, const HeadingControlParams& hc,
                  int escape_turn_speed, WheelSpeeds& out) {
  if (!active_) return false;
  if (t >= until_ || t < t0_) {
    active_ = false;
    return false;
  }
  if (p.kind == EscapeKind::kRandomWalk) {
    const unsigned mask = obstacle_mask(ir, av);
    if (mask != 0) {
      out = avoidance_speeds(ir, av, 1.0, escape_turn_speed > 0 ? escape_turn_speed : p.speed, 20);
    } else {
      HeadingControlParams h = hc;
      h.cruise = p.speed;
      out = heading_control(walk_heading_, pose.heading, h);
    }
    return true;
  }
  const bool front_clear = ir[0] <= av.thresholds[0] && ir[7] <= av.thresholds[7];
  if (t - t0_ >= min_s_ && have_heading && front_clear &&
      std::fabs(heading_error(planner_heading, pose.heading)) < p.exit_angle) {
    active_ = false;
    return false;
  }
  out = follow(ir, p, av);
  return true;
}

}  // namespace agent_host::control
