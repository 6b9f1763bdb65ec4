// Heading control: the thesis's bang-bang rule and the proportional option, checked against
// the differential-drive kinematics of frames.md (a left turn, vR > vL, increases phi).
#include <gtest/gtest.h>

#include <cmath>

#include "agent_host/control/geometry.hpp"
#include "agent_host/control/heading_control.hpp"

using namespace agent_host::control;

namespace {
// Steps a robot with frames.md kinematics for dt seconds under the given wheel speeds.
Pose2 drive(Pose2 p, WheelSpeeds s, double dt) {
  const double vl = s.left * kCmPerStep, vr = s.right * kCmPerStep, v = (vl + vr) / 2;
  p.x += v * std::cos(p.heading) * dt;
  p.z += v * std::sin(p.heading) * dt;
  p.heading = wrap_angle(p.heading + (vr - vl) / kAxleCm * dt);
  return p;
}
}  // namespace

TEST(HeadingControl, BangBangRule) {
  HeadingControlParams p;
  EXPECT_EQ(heading_control(0.3, 0.3 + 0.01, p), (WheelSpeeds{200, 200}));  // within 1 degree
  EXPECT_EQ(heading_control(0.5, 0.0, p), (WheelSpeeds{150, 200}));        // left turn
  EXPECT_EQ(heading_control(-0.5, 0.0, p), (WheelSpeeds{200, 150}));       // right turn
  // Shorter side across the +-pi seam: from 3.0 to -3.0 is +0.28 rad, a left turn.
  EXPECT_EQ(heading_control(-3.0, 3.0, p), (WheelSpeeds{150, 200}));
  EXPECT_EQ(heading_control(3.0, -3.0, p), (WheelSpeeds{200, 150}));
}

TEST(HeadingControl, BothModesConvergeUnderFramesKinematics) {
  for (HeadingMode mode : {HeadingMode::kBangBang, HeadingMode::kProportional}) {
    HeadingControlParams p;
    p.mode = mode;
    for (double target = -3.1; target < 3.1; target += 0.7) {
      Pose2 pose{60, 120, 0.4};
      for (int k = 0; k < 300; ++k) pose = drive(pose, heading_control(target, pose.heading, p), 0.1);
      EXPECT_LT(std::fabs(heading_error(target, pose.heading)), 0.05) << "target " << target;
    }
  }
}

TEST(HeadingControl, ProportionalSaturatesAndStaysInLimits) {
  HeadingControlParams p;
  p.mode = HeadingMode::kProportional;
  p.kp = 300;
  const WheelSpeeds small = heading_control(0.1, 0.0, p);
  EXPECT_EQ(small, (WheelSpeeds{170, 230}));
  const WheelSpeeds big = heading_control(2.0, 0.0, p);
  EXPECT_EQ(big, (WheelSpeeds{0, 400}));
  p.cruise = 900;
  p.max_turn = 2000;
  const WheelSpeeds capped = heading_control(3.0, 0.0, p);
  EXPECT_LE(std::abs(capped.left), 1000);
  EXPECT_LE(std::abs(capped.right), 1000);
  EXPECT_EQ(heading_control(NAN, 0.0, p), (WheelSpeeds{0, 0}));
}

TEST(HeadingControl, BangBangSpinsOnTheSpotAboveSpinAbove) {
  HeadingControlParams p;
  p.spin_above = kPi / 2;
  EXPECT_EQ(heading_control(0.5, 0.0, p), (WheelSpeeds{150, 200}));     // below: the thesis's turn
  EXPECT_EQ(heading_control(2.0, 0.0, p), (WheelSpeeds{-200, 200}));    // above, left
  EXPECT_EQ(heading_control(-2.0, 0.0, p), (WheelSpeeds{200, -200}));   // above, right
  EXPECT_EQ(heading_control(-3.0, 3.0, p), (WheelSpeeds{150, 200}));    // the short way across the seam
  // Turning back (180 degrees): on the spot down to 0.5 rad of error, then the thesis's turn, it
  // takes under 10 s and ends close to where it began; the thesis's turn alone takes about 26 s
  // on a loop of about 18 cm radius.
  auto turn_back = [](const HeadingControlParams& q, double& travel) {
    Pose2 pose{60, 120, 0.0};
    int k = 0;
    for (; k < 600 && std::fabs(heading_error(3.0, pose.heading)) > 0.05; ++k)
      pose = drive(pose, heading_control(3.0, pose.heading, q), 0.1);
    travel = std::hypot(pose.x - 60, pose.z - 120);
    return k * 0.1;
  };
  double spin_travel = 0, loop_travel = 0;
  p.spin_above = 0.5;
  const double spin_s = turn_back(p, spin_travel), loop_s = turn_back(HeadingControlParams{}, loop_travel);
  EXPECT_LT(spin_s, 10.0);
  EXPECT_LT(spin_travel, 12.0);
  EXPECT_GT(loop_s, 20.0);
  EXPECT_GT(loop_travel, 30.0);
  p.spin_above = 0.0;
  EXPECT_NE(validate(p), "");
  p.spin_above = kPi;
  p.spin_speed = 1001;
  EXPECT_NE(validate(p), "");
}
