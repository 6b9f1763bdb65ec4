// The hybrid controller step: safety stops, avoidance before planning with hit reports,
// planner steering, camera target reports, completion, and the wall-oscillation mitigation.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "agent_host/control/hybrid_controller.hpp"

using namespace agent_host::control;

namespace {
struct Arena {
  std::vector<std::uint8_t> occ = std::vector<std::uint8_t>(120 * 240, 0);
  MapView view;
  Arena() {
    view.rows = 120;
    view.cols = 240;
    view.occupancy = occ.data();
  }
};

ControllerInputs clear_inputs(const Pose2& pose, const MapView* map = nullptr) {
  ControllerInputs in;
  in.pose = pose;
  in.map = map;
  return in;
}
}  // namespace

TEST(HybridController, StopsOnStalePoseLinkDownAndMissingMap) {
  HybridController c;
  ControllerInputs in = clear_inputs({60, 120, 0});
  auto out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kSafetyStop);
  EXPECT_EQ(out.stop_reason, kStopNoMap);
  Arena a;
  in.map = &a.view;
  in.pose_age_s = 0.301;
  out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kSafetyStop);
  EXPECT_EQ(out.stop_reason, kStopPoseStale);
  EXPECT_EQ(out.speeds, (WheelSpeeds{0, 0}));
  in.map = nullptr;
  in.pose_age_s = 0.0;
  in.link = LinkState::kReconnecting;
  in.pose_valid = false;
  in.ir[0] = 4000;  // even with an obstacle: no motion, no reports
  out = c.step(in);
  EXPECT_EQ(out.stop_reason, kStopLinkDown | kStopPoseStale);
  EXPECT_TRUE(out.observations.empty());
  in.pose_age_s = NAN;
  in.link = LinkState::kUp;
  in.pose_valid = true;
  EXPECT_EQ(c.step(in).stop_reason, kStopPoseStale);
}

TEST(HybridController, AvoidsBeforePlanningAndReportsHits) {
  Arena a;
  HybridController c;
  ControllerInputs in = clear_inputs({60.2, 120.3, 0.0}, &a.view);
  in.ir[7] = 300;  // front left: turn right
  const auto out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kAvoid);
  EXPECT_EQ(out.speeds, (WheelSpeeds{200, -100}));
  ASSERT_EQ(out.proximity_hits.size(), 1u);
  EXPECT_EQ(out.proximity_hits[0].sensor, 7);
  ASSERT_EQ(out.observations.size(), 1u);
  EXPECT_EQ(out.observations[0].sensor, 1);
  EXPECT_EQ(out.observations[0].index, 7);
  const double a7 = 17.0 * kPi / 180;
  EXPECT_DOUBLE_EQ(out.observations[0].x, std::floor(60.2 + 6.5 * std::cos(a7)) + 0.5);
  EXPECT_DOUBLE_EQ(out.observations[0].z, std::floor(120.3 + 6.5 * std::sin(a7)) + 0.5);
}

TEST(HybridController, PlannerSteersTowardUnknownAndReportsTargets) {
  Arena a;
  for (int i = 0; i < 120; ++i)
    for (int j = 200; j < 240; ++j) a.occ[std::size_t(i) * 240 + j] = 127;  // unknown at high z
  HybridController c;
  ControllerInputs in = clear_inputs({60, 100, 0.0}, &a.view);
  std::vector<TargetDetection> det(1);
  det[0].bearing = 0.0;
  det[0].centre_range_cm = 50;
  in.detections = &det;
  const auto out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kPlanner);
  EXPECT_NEAR(out.heading_cmd, kPi / 2, 0.05);       // toward +z
  EXPECT_EQ(out.speeds, (WheelSpeeds{175, 225}));    // left turn from heading 0, at the cruise speed
  HybridController th(*controller_preset("thesis"));
  EXPECT_EQ(th.step(in).speeds, (WheelSpeeds{150, 200}));  // the thesis's 200/150 turn
  ASSERT_EQ(out.camera_targets.size(), 1u);
  EXPECT_NEAR(out.camera_targets[0].x, 110, 1e-9);
  EXPECT_EQ(out.observations.back().sensor, 2);
  // the map is kept: the next step without a map still plans
  in.map = nullptr;
  in.pose.heading = kPi / 2;
  EXPECT_EQ(c.step(in).speeds, (WheelSpeeds{200, 200}));
}

TEST(HybridController, RunCompleteIsStickyAndStops) {
  Arena a;
  HybridController c;
  ControllerInputs in = clear_inputs({60, 120, 0}, &a.view);
  in.run_complete = true;
  EXPECT_EQ(c.step(in).mode, Mode::kDone);
  in.run_complete = false;
  const auto out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kDone);
  EXPECT_EQ(out.stop_reason, kStopRunComplete);
  EXPECT_EQ(out.speeds, (WheelSpeeds{0, 0}));
}

TEST(HybridController, OscillationMitigationHoldsAvoidance) {
  Arena a;
  ControllerParams p;
  EXPECT_EQ(p.avoid_hold_steps, 0);  // thesis default: off
  p.avoid_hold_steps = 2;
  p.release_ratio = 0.5;
  HybridController c(p);
  ControllerInputs in = clear_inputs({60, 120, 0}, &a.view);
  in.ir[0] = 300;
  EXPECT_EQ(c.step(in).mode, Mode::kAvoid);
  in.ir[0] = 150;  // below threshold but above 0.5 * threshold: still avoiding
  auto out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kAvoid);
  EXPECT_EQ(out.speeds, (WheelSpeeds{50, 200}));
  EXPECT_TRUE(out.proximity_hits.empty());  // hits only above the calibrated threshold
  in.ir[0] = 0;
  EXPECT_EQ(c.step(in).mode, Mode::kAvoid);  // hold 1
  EXPECT_EQ(c.step(in).mode, Mode::kAvoid);  // hold 2
  EXPECT_NE(c.step(in).mode, Mode::kAvoid);
}

TEST(HybridController, InvalidParametersAreRefusedByName) {
  ControllerParams p;
  p.release_ratio = 0;
  EXPECT_THROW(HybridController{p}, std::invalid_argument);
  p = ControllerParams{};
  p.planner.distance_exponent = -1;
  try {
    HybridController c(p);
    FAIL() << "accepted a negative exponent";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("distance_exponent"), std::string::npos);
  }
  HybridController c;
  p = ControllerParams{};
  p.heading.max_speed = 5000;
  EXPECT_NE(c.set_params(p), "");
  EXPECT_EQ(c.params().heading.max_speed, 1000);  // previous parameters kept
}
