// Stuck detection and escape: the detector's three criteria on scripted tracks, and closed-loop
// runs (closed_loop_world.hpp) where the planner pulls the robot into a wall it meets head-on and
// into a dead-end corridor: the thesis's controller stays trapped, the default one gets out.
#include <gtest/gtest.h>

#include "closed_loop_world.hpp"

using namespace agent_host::control;
using namespace closed_loop;

namespace {
MapView grid120x240() {
  MapView g;
  g.rows = 120;
  g.cols = 240;
  return g;
}
}  // namespace

TEST(StuckDetector, StandingStillFiresNoDisplacementAfterItsWindowOnly) {
  StuckDetector d;
  d.configure(StuckParams{}, grid120x240());
  unsigned bits = 0;
  for (int k = 0; k <= 149; ++k) bits |= d.update(k * 0.1, {60, 120, 0}, false);
  EXPECT_EQ(bits, 0u) << "fired before 15 s of history";
  EXPECT_TRUE(d.update(15.0, {60, 120, 0}, false) & kStuckNoDisplacement);
}

TEST(StuckDetector, AWindowThatRoundsBelowTheOldestSampleUsesIt) {
  // 22.54 - 7.54 >= 15 but 22.54 - 15 < 7.54 in doubles: the window's start is the oldest sample.
  StuckDetector d;
  d.configure(StuckParams{}, grid120x240());
  ASSERT_GE(22.54 - 7.54, 15.0);
  ASSERT_LT(22.54 - 15.0, 7.54);
  EXPECT_EQ(d.update(7.54, {60, 120, 0}, false), 0u);
  EXPECT_TRUE(d.update(22.54, {60, 120, 0}, false) & kStuckNoDisplacement);
}

TEST(StuckDetector, DrivingThroughFreshCellsIsProgress) {
  StuckDetector d;
  d.configure(StuckParams{}, grid120x240());
  for (int k = 0; k < 900; ++k) {  // 90 s at 2.58 cm/s along a lawnmower track
    const double s = k * 0.1 * 2.58;
    const int lane = static_cast<int>(s / 200);
    const double z = 20 + std::fmod(s, 200.0);
    ASSERT_EQ(d.update(k * 0.1, {10.0 + 14 * lane, lane % 2 ? 240 - z : z, 0}, false), 0u) << "t " << k * 0.1;
  }
}

TEST(StuckDetector, PacingOverTheOwnTrailFiresNoNewCells) {
  StuckParams p;
  p.min_displacement_cm = 0;  // only (a): at the turning points the net displacement is small too
  StuckDetector d;
  d.configure(p, grid120x240());
  unsigned bits = 0;
  for (int k = 0; k < 800 && !bits; ++k) {  // back and forth over 40 cm: moving, but nothing new
    const double s = std::fmod(k * 0.1 * 2.58, 80.0);
    bits = d.update(k * 0.1, {60, 100 + (s < 40 ? s : 80 - s), 0}, false);
  }
  EXPECT_EQ(bits, static_cast<unsigned>(kStuckNoNewCells));
  EXPECT_LT(d.last_new_cells(), StuckParams{}.min_new_cells);
}

TEST(StuckDetector, AvoidingInOnePlaceFiresRepeatedAvoidance) {
  StuckParams p;
  p.min_displacement_cm = 0;  // only (c)
  p.min_new_cells = 0;
  StuckDetector d;
  d.configure(p, grid120x240());
  unsigned bits = 0;
  for (int k = 0; k <= 200; ++k)  // wobbling 8 cm in front of a wall, avoiding 70 % of the time
    bits |= d.update(k * 0.1, {60, 110 + 4 * std::sin(k * 0.3), 0}, k % 10 < 7);
  EXPECT_EQ(bits, static_cast<unsigned>(kStuckRepeatedAvoidance));
  EXPECT_GT(d.last_avoid_fraction(), 0.5);
}

TEST(StuckDetector, DisabledNeverFires) {
  StuckParams p;
  p.enabled = false;
  StuckDetector d;
  d.configure(p, grid120x240());
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(d.update(k * 0.1, {60, 120, 0}, true), 0u);
}

TEST(StuckDetector, RejectsBadWindows) {
  StuckParams p;
  p.window_s = -1;
  EXPECT_NE(validate(p), "");
  p = {};
  p.max_avoid_fraction = 0;
  EXPECT_NE(validate(p), "");
  EXPECT_EQ(validate(StuckParams{}), "");
}

// An interior wall across the robot's way (x 25..95 at z = 120); the unknown cells behind it
// (z >= 150) pull the planner straight through it. The robot starts facing it head-on.
World head_on_world() {
  World w(120, 240);
  w.add(25, 120, 95, 120);
  return w;
}

TEST(StuckEscape, ThesisControllerStaysAtAWallMetHeadOn) {
  const World w = head_on_world();
  const auto occ = free_map_with_unknown_beyond(w, 150);
  const Outcome r = closed_loop::run(w, *controller_preset("thesis"), {60, 100, kPi / 2}, occ, 130, 400);
  EXPECT_LT(r.reached_at_s, 0) << "the thesis's controller got past the wall";
  EXPECT_TRUE(r.escapes.empty());
}

TEST(StuckEscape, DefaultControllerGetsRoundAWallMetHeadOn) {
  const World w = head_on_world();
  const auto occ = free_map_with_unknown_beyond(w, 150);
  const Outcome r = closed_loop::run(w, ControllerParams{}, {60, 100, kPi / 2}, occ, 130, 400);
  EXPECT_GE(r.reached_at_s, 0) << "still below the wall; furthest z " << r.max_z;
}

// A dead-end corridor (x 50..70, open at z = 60, closed at z = 200) with the unknown cells
// beyond its closed end (z >= 210): the planner pulls the robot to the dead end and holds it.
World dead_end_world() {
  World w(120, 240);
  w.add(50, 60, 50, 200);
  w.add(70, 60, 70, 200);
  w.add(50, 200, 70, 200);
  return w;
}

TEST(StuckEscape, ThesisControllerStaysInADeadEndCorridor) {
  const World w = dead_end_world();
  const auto occ = free_map_with_unknown_beyond(w, 210);
  const Outcome r = closed_loop::run(w, *controller_preset("thesis"), {60, 150, kPi / 2}, occ, 205, 900);
  EXPECT_LT(r.reached_at_s, 0);
  EXPECT_LT(r.max_z, 200.0);
}

TEST(StuckEscape, DefaultControllerLeavesADeadEndCorridorByWallFollowing) {
  const World w = dead_end_world();
  const auto occ = free_map_with_unknown_beyond(w, 210);
  const Outcome r = closed_loop::run(w, ControllerParams{}, {60, 150, kPi / 2}, occ, 205, 900);
  EXPECT_GE(r.reached_at_s, 0) << "furthest z " << r.max_z << ", escapes " << r.escapes.size();
  ASSERT_FALSE(r.escapes.empty());
  EXPECT_EQ(r.escapes.front().kind, EscapeKind::kWallFollow);
  EXPECT_EQ(r.escapes.front().count, 1u);
  EXPECT_NE(r.escapes.front().trigger, 0u);
  EXPECT_NE(r.escapes.front().reason.find("stuck"), std::string::npos) << r.escapes.front().reason;
}

TEST(StuckEscape, RandomWalkAlsoLeavesTheDeadEnd) {
  const World w = dead_end_world();
  const auto occ = free_map_with_unknown_beyond(w, 210);
  ControllerParams p;
  p.escape.kind = EscapeKind::kRandomWalk;
  const Outcome r = closed_loop::run(w, p, {60, 150, kPi / 2}, occ, 205, 1800);
  ASSERT_FALSE(r.escapes.empty());
  EXPECT_EQ(r.escapes.front().kind, EscapeKind::kRandomWalk);
  EXPECT_GE(r.reached_at_s, 0) << "furthest z " << r.max_z << ", escapes " << r.escapes.size();
}
