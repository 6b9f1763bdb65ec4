// Heading control: wheel speeds that turn the robot toward the planner heading theta.
// Default: the thesis's bang-bang rule (Appendix C); option: a proportional controller.
#pragma once

#include <string>

#include "agent_host/control/types.hpp"

namespace agent_host::control {

enum class HeadingMode { kBangBang = 0, kProportional = 1 };

struct HeadingControlParams {
  HeadingMode mode = HeadingMode::kBangBang;
  int cruise = 200;            // steps/s, both wheels when on heading
  int turn_outer = 200;        // steps/s, outer wheel while turning (bang-bang)
  int turn_inner = 150;        // steps/s, inner wheel while turning (bang-bang)
  double tolerance = 0.0175;   // rad (1 degree): within it, drive straight
  // Bang-bang: an error above spin_above turns on the spot at +-spin_speed instead (pi = never,
  // the thesis). The 200/150 turn is a loop of about 18 cm radius at 7 degrees/s, so turning
  // back takes some 26 s and does not fit in a 30 cm corridor; on the spot it takes about 3 s.
  double spin_above = kPi;     // rad, (0, pi]
  int spin_speed = 200;        // steps/s, 0..1000
  double kp = 300.0;           // proportional: steps/s of wheel difference per rad of error / 2
  int max_turn = 200;          // proportional: cap on |kp * error|, steps/s
  bool slow_when_off = false;  // proportional: scale cruise by max(cos(error), 0)
  int max_speed = 1000;        // final clamp on each wheel, steps/s (never above 1000)
};

std::string validate(const HeadingControlParams& p);

// Heading error theta - phi wrapped to [-pi, pi): positive means turn left (counter-clockwise
// seen from above, increasing phi per frames.md).
double heading_error(double theta, double phi);

// Bang-bang: |error| > tolerance turns on the shorter side with [inner, outer] (left turn,
// right wheel faster) or [outer, inner]; otherwise [cruise, cruise]. The thesis's code assigns
// [200,150] when theta > phi in its own frame, where a right turn increases the heading; in
// ours (frames.md) a left turn increases it, so the wheel that leads is chosen by the sign of
// the wrapped error, which is what makes the rule converge.
// With |error| > spin_above, bang-bang turns on the spot: [-spin_speed, spin_speed] (left).
// Proportional: left = c - u, right = c + u with u = clamp(kp * error, +-max_turn).
WheelSpeeds heading_control(double theta, double phi, const HeadingControlParams& p);

}  // namespace agent_host::control
