// Planner and controller inputs that must not produce NaN, crash or motion: non-finite poses,
// peers on top of the robot, robots far outside the map, empty maps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "agent_host/control/hybrid_controller.hpp"
#include "planner_testing.hpp"

using namespace agent_host::control;

TEST(PlannerRobustness, NonFiniteInputsGiveNoForce) {
  std::mt19937 rng(1);
  auto m = agent_host::control::testing::random_map(rng, 120, 240);
  PotentialPlanner pl;
  ASSERT_EQ(pl.set_map(m.view), "");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(pl.plan({nan, 10, 0}, {}).has_force);
  const PlannerResult r = pl.plan({60, 120, 0}, {{1, {nan, 3, 0}, 100}, {2, {60, 120, 0}, 100}},
                                  {{INFINITY, 0}});
  EXPECT_TRUE(std::isfinite(r.force.x) && std::isfinite(r.force.z));
  EXPECT_EQ(r.agent_force.x, 0.0);  // the NaN peer is skipped, the one on top pushes nowhere
  EXPECT_EQ(r.payload_force.x, 0.0);
}

TEST(PlannerRobustness, FarOutsideTheMapStaysFinite) {
  std::mt19937 rng(2);
  auto m = agent_host::control::testing::random_map(rng, 64, 64);
  PotentialPlanner pl;
  pl.set_map(m.view);
  for (double far : {-1e12, -500.0, 1e7, 1e15}) {
    const PlannerResult r = pl.plan({far, far / 2, 0}, {});
    EXPECT_TRUE(std::isfinite(r.force.x) && std::isfinite(r.force.z)) << far;
  }
}

TEST(PlannerRobustness, KnownMapHasNoForceAndControllerKeepsHeading) {
  std::vector<std::uint8_t> occ(120 * 240, 0);  // all explored: no charge anywhere
  MapView m;
  m.rows = 120;
  m.cols = 240;
  m.occupancy = occ.data();
  HybridController c;
  ControllerInputs in;
  in.pose = {60, 120, 1.0};
  in.map = &m;
  const auto out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kPlanner);
  EXPECT_FALSE(out.plan.has_force);
  EXPECT_EQ(out.speeds, (WheelSpeeds{200, 200}));  // no target heading yet: keep going straight
}
