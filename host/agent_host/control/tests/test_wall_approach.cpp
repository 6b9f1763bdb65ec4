// Closed loop at the arena wall (frames.md kinematics, IR from the Webots calibration table,
// no collision physics): the planner pulls toward unknown cells along the wall. With the
// thesis's symmetric Table 1 a wall met head-on cancels out and the robot drives on into it;
// the escape option must keep it off the wall.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "agent_host/control/geometry.hpp"
#include "agent_host/control/hybrid_controller.hpp"
#include "closed_loop_world.hpp"

using namespace agent_host::control;

namespace {
constexpr double kW = 120, kL = 240;

using closed_loop::ir_value;   // the calibration table, shared with the closed-loop world

// Distance from the robot centre to the arena wall along angle a.
double wall_distance(const Pose2& p, double a) {
  const double c = std::cos(a), s = std::sin(a);
  double d = 1e9;
  if (c > 1e-9) d = std::min(d, (kW - p.x) / c);
  if (c < -1e-9) d = std::min(d, -p.x / c);
  if (s > 1e-9) d = std::min(d, (kL - p.z) / s);
  if (s < -1e-9) d = std::min(d, -p.z / s);
  return d;
}

// Smallest clearance between the robot's body and the wall over a run from `start`.
double min_clearance(const ControllerParams& params, Pose2 pose) {
  std::vector<std::uint8_t> occ(120 * 240, 0);
  for (int i = 0; i < 120; ++i)
    for (int j = 232; j < 240; ++j) occ[std::size_t(i) * 240 + j] = 127;  // unknown strip at the wall
  MapView map;
  map.rows = 120;
  map.cols = 240;
  map.occupancy = occ.data();
  HybridController c(params);
  double clearance = 1e9;
  for (int step = 0; step < 800; ++step) {
    ControllerInputs in;
    in.pose = pose;
    in.map = step == 0 ? &map : nullptr;
    for (int k = 0; k < kNumIr; ++k)
      in.ir[k] = ir_value(wall_distance(pose, pose.heading + ir_heading_rad(k)) - kIrRadiusCm);
    const ControllerOutputs out = c.step(in);
    const double vl = out.speeds.left * kCmPerStep, vr = out.speeds.right * kCmPerStep;
    pose.x += (vl + vr) / 2 * std::cos(pose.heading) * 0.1;
    pose.z += (vl + vr) / 2 * std::sin(pose.heading) * 0.1;
    pose.heading = wrap_angle(pose.heading + (vr - vl) / kAxleCm * 0.1);
    const double gap = std::min({pose.x, kW - pose.x, pose.z, kL - pose.z}) - kBodyRadiusCm;
    clearance = std::min(clearance, gap);
    if (gap < -5) break;  // through the wall: no need to go on
  }
  return clearance;
}
}  // namespace

TEST(WallApproach, ThesisBraitenbergDrivesIntoAHeadOnWall) {
  IrReadings ir{4095, 4095, 0, 0, 0, 0, 4095, 4095};  // wall straight ahead, close
  EXPECT_EQ(braitenberg_speeds(ir, BraitenbergParams{}), (WheelSpeeds{200, 200}));
  EXPECT_LT(min_clearance(*controller_preset("thesis"), {60, 215, kPi / 2}), 0.0);
}

TEST(WallApproach, EscapeTurnKeepsTheRobotOffTheWall) {
  ControllerParams p = *controller_preset("thesis");
  p.escape_turn_speed = 200;
  for (const Pose2& start : {Pose2{60, 215, kPi / 2}, Pose2{60, 215, 1.2}, Pose2{30, 220, 0.8},
                             Pose2{100, 200, 2.0}})
    EXPECT_GT(min_clearance(p, start), 0.0) << start.x << " " << start.z << " " << start.heading;
}

TEST(WallApproach, DefaultControllerTurnsAtAHeadOnWall) {
  EXPECT_EQ(ControllerParams{}.escape_turn_speed, 200);
  for (const Pose2& start : {Pose2{60, 215, kPi / 2}, Pose2{30, 220, 0.8}})
    EXPECT_GT(min_clearance(ControllerParams{}, start), 0.0) << start.x << " " << start.z;
}
