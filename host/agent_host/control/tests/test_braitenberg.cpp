// Braitenberg avoidance against Table 1 and the thesis's code, and proximity hit cells.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "agent_host/control/braitenberg.hpp"
#include "agent_host/control/geometry.hpp"

using namespace agent_host::control;

namespace {
const double kTable1[2][8] = {{-1, -1, -0.05, 0.5, -0.5, 0.5, 1, 1},
                              {1, 1, 0.5, -0.5, 0.5, -0.5, -1, -1}};
MapView arena() {
  MapView g;
  g.rows = 120;
  g.cols = 240;
  return g;
}
}  // namespace

TEST(Braitenberg, DefaultsAreTable1) {
  BraitenbergParams p;
  for (int w = 0; w < 2; ++w)
    for (int k = 0; k < 8; ++k) EXPECT_DOUBLE_EQ(p.weights[w][k], kTable1[w][k]);
  EXPECT_EQ(p.base, (WheelSpeeds{200, 200}));
}

TEST(Braitenberg, SingleSensorMatchesTable1Column) {
  BraitenbergParams p;
  for (int k = 0; k < 8; ++k) {
    IrReadings ir{};
    ir[k] = 300;  // above the default threshold
    const WheelSpeeds s = braitenberg_speeds(ir, p);
    const auto expect = [&](int w) {
      return std::clamp(200.0 + std::round(300 * kTable1[w][k]), -200.0, 200.0);
    };
    EXPECT_EQ(s.left, expect(0)) << "sensor " << k;
    EXPECT_EQ(s.right, expect(1)) << "sensor " << k;
  }
}

TEST(Braitenberg, FrontRightObstacleTurnsLeft) {
  IrReadings ir{};
  ir[0] = 400;  // ps0, front right
  const WheelSpeeds s = braitenberg_speeds(ir, BraitenbergParams{});
  EXPECT_EQ(s, (WheelSpeeds{-200, 200}));  // 200-400 clamped, 200+400 clamped
  ir = {};
  ir[7] = 150;
  ir[6] = 250;  // ps6 only above threshold: ps7 does not count (thesis code)
  EXPECT_EQ(braitenberg_speeds(ir, BraitenbergParams{}), (WheelSpeeds{200, -50}));
}

TEST(Braitenberg, AllInputsModeUsesEverySensor) {
  BraitenbergParams p;
  p.inputs = BraitenbergInputs::kAll;
  IrReadings ir{10, 20, 40, 0, 0, 0, 0, 30};
  // left: 200 -10 -20 -2 +30 = 198 ; right: 200 +10 +20 +20 -30 = 220 -> 200
  EXPECT_EQ(braitenberg_speeds(ir, p), (WheelSpeeds{198, 200}));
}

TEST(Braitenberg, ClampIsConfigurableButNeverBeyondFirmwareLimit) {
  BraitenbergParams p;
  p.clamp_min = -5000;
  p.clamp_max = 5000;
  IrReadings ir{};
  ir[0] = 4000;
  const WheelSpeeds s = braitenberg_speeds(ir, p);
  EXPECT_EQ(s, (WheelSpeeds{-1000, 1000}));
}

TEST(Braitenberg, ObstacleMaskPerSensorThreshold) {
  BraitenbergParams p;
  p.thresholds = {100, 200, 300, 400, 500, 600, 700, 800};
  IrReadings ir{101, 200, 301, 0, 0, 0, 0, 801};
  EXPECT_EQ(obstacle_mask(ir, p), 0b10000101u);  // strictly above
  EXPECT_EQ(obstacle_mask(ir, p, 0.5), 0b10000111u);
}

TEST(ProximityHits, CellAtEndOfRay) {
  BraitenbergParams p;
  const Pose2 pose{60.2, 100.7, 0.4};
  const auto hits = proximity_hits(pose, 0b00100001u, p, arena());
  ASSERT_EQ(hits.size(), 2u);
  for (const auto& h : hits) {
    const Vec2 e = ray_point(pose, ir_heading_rad(h.sensor), 6.5);
    EXPECT_EQ(h.row, static_cast<int>(std::floor(e.x)));
    EXPECT_EQ(h.col, static_cast<int>(std::floor(e.z)));
    EXPECT_DOUBLE_EQ(h.x, h.row + 0.5);
    EXPECT_DOUBLE_EQ(h.z, h.col + 0.5);
  }
  EXPECT_EQ(hits[0].sensor, 0);
  EXPECT_EQ(hits[1].sensor, 5);
}

TEST(ProximityHits, RaysLeavingTheArenaAreDropped) {
  const Pose2 pose{2.0, 120.0, kPi};  // facing -x, next to the x = 0 wall
  const auto hits = proximity_hits(pose, 0xFFu, BraitenbergParams{}, arena());
  for (const auto& h : hits) EXPECT_NE(h.sensor, 0) << "front ray ends at x < 0";
  EXPECT_LT(hits.size(), 8u);
}
