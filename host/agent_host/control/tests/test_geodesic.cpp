// The geodesic cell term: charged cells pull along the shortest path around known walls,
// enclosed charge does not pull, and with no wall in the map it points where the thesis's
// straight-line sum points.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "agent_host/control/geodesic.hpp"
#include "agent_host/control/hybrid_controller.hpp"
#include "agent_host/control/planner.hpp"

using namespace agent_host::control;

namespace {

// A 120 x 240 cm map at 1 cm: everything free (0) unless set.
struct Map {
  std::vector<std::uint8_t> occ = std::vector<std::uint8_t>(120 * 240, 0);
  MapView view() {
    MapView v;
    v.rows = 120;
    v.cols = 240;
    v.occupancy = occ.data();
    return v;
  }
  void fill(int i0, int i1, int j0, int j1, std::uint8_t q) {
    for (int i = i0; i < i1; ++i)
      for (int j = j0; j < j1; ++j) occ[std::size_t(i) * 240 + j] = q;
  }
};

PlannerParams geodesic_params() {
  PlannerParams p;
  p.geodesic.enabled = true;
  return p;
}

double angle_between(Vec2 a, Vec2 b) {
  return std::acos(std::clamp((a.x * b.x + a.z * b.z) / (std::hypot(a.x, a.z) * std::hypot(b.x, b.z)), -1.0, 1.0));
}

}  // namespace

TEST(Geodesic, WithoutWallsPullsLikeTheStraightLineSum) {
  Map m;
  m.fill(80, 110, 150, 200, kOccupancyUnknown);  // one unexplored region ahead and to the right
  PotentialPlanner euclid;
  PotentialPlanner geo(geodesic_params());
  const MapView v = m.view();
  ASSERT_EQ(euclid.set_map(v), "");
  ASSERT_EQ(geo.set_map(v), "");
  const Pose2 at{30, 40, 0};
  const Vec2 fe = euclid.plan(at, {}).cell_force, fg = geo.plan(at, {}).cell_force;
  EXPECT_LT(angle_between(fe, fg), 0.1) << "both point at the region";
  // Same scale: the pooled sum is the same charge at nearly the same distances.
  EXPECT_NEAR(std::hypot(fg.x, fg.z) / std::hypot(fe.x, fe.z), 1.0, 0.3);
}

TEST(Geodesic, AWallBetweenRobotAndChargePullsTowardTheGapNotIntoTheWall) {
  Map m;
  m.fill(0, 120, 150, 240, kOccupancyUnknown);  // unexplored beyond z = 150
  m.fill(0, 100, 118, 120, kOccupancyMax);      // a found wall at z = 118..120, gap at x > 100
  PotentialPlanner euclid;
  PotentialPlanner geo(geodesic_params());
  ASSERT_EQ(euclid.set_map(m.view()), "");
  ASSERT_EQ(geo.set_map(m.view()), "");
  const Pose2 at{30, 100, 0};  // below the wall, far from the gap
  const PlannerResult e = euclid.plan(at, {}), g = geo.plan(at, {});
  // The straight-line sum points straight at the wall (+z); the geodesic term toward the gap (+x).
  EXPECT_GT(e.cell_force.z, 2 * std::fabs(e.cell_force.x));
  EXPECT_GT(g.cell_force.x, 0.0);
  EXPECT_GT(g.cell_force.x, std::fabs(g.cell_force.z)) << "heading " << g.heading;
}

TEST(Geodesic, ChargeEnclosedByWallsDoesNotPull) {
  Map m;
  m.fill(60, 80, 60, 80, kOccupancyUnknown);  // the inside of a box
  m.fill(56, 84, 56, 60, kOccupancyMax);
  m.fill(56, 84, 80, 84, kOccupancyMax);
  m.fill(56, 60, 56, 84, kOccupancyMax);
  m.fill(80, 84, 56, 84, kOccupancyMax);
  m.fill(100, 120, 200, 240, kOccupancyUnknown);  // an open unexplored corner far away
  PotentialPlanner geo(geodesic_params());
  ASSERT_EQ(geo.set_map(m.view()), "");
  const Pose2 at{70, 40, 0};  // just below the box
  const Vec2 f = geo.plan(at, {}).cell_force;
  // Only the far corner pulls (+x, +z); the box's unknown inside, much nearer, does not.
  EXPECT_GT(f.z, 0.0);
  EXPECT_GT(f.x, 0.0);
  // The box's wall band still pulls from outside (its cells must be swept), so the box side is
  // reachable: the distance to a wall block is finite, to the inside it is not.
  GeodesicField field;
  PlannerParams p = geodesic_params();
  PotentialPlanner tmp(p);
  ASSERT_EQ(tmp.set_map(m.view()), "");
  field.set_map(m.view(), tmp.charges(), p.geodesic);
  const std::vector<float> d = field.distances(at);
  const int inside = (70 / 4) * field.cols() + (70 / 4);
  EXPECT_LT(d[static_cast<std::size_t>(inside)], 0.0f) << "the box's inside is unreachable";
  const int corner = (110 / 4) * field.cols() + (220 / 4);
  EXPECT_GT(d[static_cast<std::size_t>(corner)], 150.0f);
}

TEST(Geodesic, ARobotAgainstAWallStillFindsAWayOut) {
  Map m;
  m.fill(0, 120, 200, 240, kOccupancyUnknown);
  m.fill(0, 120, 100, 102, kOccupancyMax);  // a long wall, the robot touching it from below
  m.fill(0, 60, 102, 200, kOccupancyMax);   // and a solid block above the left half
  PotentialPlanner geo(geodesic_params());
  ASSERT_EQ(geo.set_map(m.view()), "");
  // With the wall across the whole arena there is no path: nothing pulls, and plan() says so
  // rather than pointing through the wall.
  const PlannerResult none = geo.plan({30, 97, 0}, {});
  EXPECT_FALSE(none.has_force);
  m.fill(90, 120, 100, 102, 0);  // open a door at x = 90..120
  ASSERT_EQ(geo.set_map(m.view()), "");
  const PlannerResult out = geo.plan({30, 97, 0}, {});
  ASSERT_TRUE(out.has_force);
  EXPECT_GT(out.cell_force.x, 0.0) << "toward the door";
}

TEST(Geodesic, BadParametersAreRefused) {
  PlannerParams p = geodesic_params();
  p.geodesic.block_cm = 0;
  EXPECT_NE(validate(p), "");
  p = geodesic_params();
  p.geodesic.inflate = 9;
  EXPECT_NE(validate(p), "");
  p = geodesic_params();
  p.geodesic.obstacle_p = 1.5;
  EXPECT_NE(validate(p), "");
  p = geodesic_params();
  p.geodesic.lookahead_cm = std::nan("");
  EXPECT_NE(validate(p), "");
  EXPECT_EQ(validate(geodesic_params()), "");
}

TEST(Geodesic, PeerShareLeavesTheCellsAPeerIsNearerToForThatPeer) {
  Map m;
  m.fill(0, 20, 0, 240, kOccupancyUnknown);     // unexplored strip along x = 0..20
  m.fill(100, 120, 0, 240, kOccupancyUnknown);  // and along x = 100..120
  PlannerParams p = geodesic_params();
  const Pose2 self{45, 120, 0};                 // nearer to the left strip
  const std::vector<Peer> peers{Peer{2, {75, 120, 0}, 100.0}};  // the peer nearer to the right one
  PotentialPlanner shared(p);
  ASSERT_EQ(shared.set_map(m.view()), "");
  p.geodesic.peer_share = 0.0;
  PotentialPlanner split(p);
  ASSERT_EQ(split.set_map(m.view()), "");
  // The cell term only (no peer repulsion in cell_force): with the split, the right strip no
  // longer pulls this robot at all, so the pull to the left is stronger on balance.
  const double fx_shared = shared.plan(self, peers).cell_force.x;
  const double fx_split = split.plan(self, peers).cell_force.x;
  EXPECT_LT(fx_shared, 0.0);
  EXPECT_LT(fx_split, fx_shared);
  // Without peers the split changes nothing.
  EXPECT_DOUBLE_EQ(split.plan(self, {}).cell_force.x, shared.plan(self, {}).cell_force.x);
  p.geodesic.peer_share = 1.5;
  EXPECT_NE(validate(p), "");
}

TEST(Geodesic, MinFillIgnoresScrapsWhileALargeUnexploredAreaIsLeft) {
  Map m;
  m.fill(0, 2, 100, 140, kOccupancyUnknown);    // a 2 cm sliver along the wall beside the robot
  m.fill(100, 120, 0, 240, kOccupancyUnknown);  // a large unexplored strip 90 cm away
  PlannerParams p = geodesic_params();
  PotentialPlanner all(p);
  ASSERT_EQ(all.set_map(m.view()), "");
  p.geodesic.min_fill = 0.3;
  PotentialPlanner filled(p);
  ASSERT_EQ(filled.set_map(m.view()), "");
  const Pose2 at{10, 120, 0};
  // Every block pulling: the near sliver wins (toward -x); with min_fill only the strip pulls.
  EXPECT_LT(all.plan(at, {}).cell_force.x, 0.0);
  const Vec2 f = filled.plan(at, {}).cell_force;
  EXPECT_GT(f.x, 0.0);
  EXPECT_GT(f.x, 5 * std::fabs(f.z));
}

TEST(Geodesic, MinFillStillSweepsTheScrapsWhenNothingElseIsLeft) {
  Map m;
  m.fill(0, 2, 100, 140, kOccupancyUnknown);  // only the sliver is left
  PlannerParams p = geodesic_params();
  PotentialPlanner all(p);
  ASSERT_EQ(all.set_map(m.view()), "");
  p.geodesic.min_fill = 0.3;
  PotentialPlanner filled(p);
  ASSERT_EQ(filled.set_map(m.view()), "");
  const Pose2 at{30, 120, 0};
  const PlannerResult a = all.plan(at, {}), f = filled.plan(at, {});
  ASSERT_TRUE(f.has_force);
  EXPECT_DOUBLE_EQ(f.cell_force.x, a.cell_force.x);
  EXPECT_LT(f.cell_force.x, 0.0);
}

TEST(Geodesic, MinFillAndFillRadiusAreValidated) {
  PlannerParams p = geodesic_params();
  p.geodesic.min_fill = -0.1;
  EXPECT_NE(validate(p), "");
  p.geodesic.min_fill = 1.1;
  EXPECT_NE(validate(p), "");
  p.geodesic.min_fill = 0.3;
  p.geodesic.fill_radius = 9;
  EXPECT_NE(validate(p), "");
  p.geodesic.fill_radius = 0;
  EXPECT_EQ(validate(p), "");
}

namespace {

// Two unexplored patches across x i0..i1 of an otherwise explored arena, at z lo0..lo1 and
// hi0..hi1.
Map patches(int i0, int i1, int lo0, int lo1, int hi0, int hi1) {
  Map m;
  m.fill(i0, i1, lo0, lo1, kOccupancyUnknown);
  m.fill(i0, i1, hi0, hi1, kOccupancyUnknown);
  return m;
}

// One near the low-z end and one at the high-z end: a robot at z 60 has the low one as its goal.
Map two_patches() { return patches(45, 75, 0, 30, 210, 240); }

PlannerParams goal_params() {
  PlannerParams p;
  p.geodesic.enabled = true;
  p.geodesic.goal_force = 100.0;
  p.geodesic.sum_weight = 0.0;
  return p;
}

}  // namespace

TEST(GeodesicGoal, GoesAroundAWallThatBlocksTheStraightLine) {
  Map m;
  m.fill(0, 120, 124, 240, kOccupancyUnknown);  // unexplored beyond z = 124
  m.fill(0, 100, 118, 122, kOccupancyMax);      // a found wall at z = 118..122, gap at x > 100
  PotentialPlanner planner(goal_params());
  ASSERT_EQ(planner.set_map(m.view()), "");
  const Pose2 at{30, 100, M_PI / 2};  // facing the wall, far from the gap
  GeodesicField field;
  field.set_map(m.view(), planner.charges(), planner.params().geodesic);
  const FrontierGoal g = field.goal(at);
  ASSERT_TRUE(g.found);
  EXPECT_GT(g.at.z, 122.0) << "the goal is beyond the wall";
  EXPECT_GT(g.at.x, 96.0) << "through the gap: the nearest goal by path, not by straight line";
  EXPECT_LT(g.waypoint.z, 118.0) << "the first leg stays on this side of the wall";
  const PlannerResult r = planner.plan(at, {});
  EXPECT_GT(r.cell_force.x, std::fabs(r.cell_force.z)) << "heading " << r.heading;
  EXPECT_NEAR(std::hypot(r.cell_force.x, r.cell_force.z), 100.0, 1e-6) << "magnitude goal_force";
}

TEST(GeodesicGoal, TwoRobotsFacingTwoFrontiersGetDifferentOnesAndAgree) {
  Map m = two_patches();
  PlannerParams p = goal_params();
  PotentialPlanner planner(p);
  ASSERT_EQ(planner.set_map(m.view()), "");
  GeodesicField field;
  field.set_map(m.view(), planner.charges(), p.geodesic);
  // Both robots nearer to the low-z frontier; b is nearer still, so a goes to the other one.
  const Pose2 a{60, 100, 0}, b{60, 70, 0};
  const FrontierGoal ga = field.goal(a, {Peer{2, b, 100.0}});
  const FrontierGoal gb = field.goal(b, {Peer{1, a, 100.0}});
  ASSERT_TRUE(ga.found);
  ASSERT_TRUE(gb.found);
  // (a block half unexplored is a goal: the patches' edge blocks are centred at z = 30, 210)
  EXPECT_LE(gb.at.z, 30.0);
  EXPECT_GE(ga.at.z, 210.0) << "a leaves b's frontier to b";
  // Alone, a would take the nearer one.
  EXPECT_LE(field.goal(a).at.z, 30.0);
  // Deterministic: the same answer again, whatever order the peers come in.
  const Pose2 c{100, 230, 0};
  const FrontierGoal g1 = field.goal(a, {Peer{2, b, 100.0}, Peer{3, c, 100.0}});
  const FrontierGoal g2 = field.goal(a, {Peer{3, c, 100.0}, Peer{2, b, 100.0}});
  const FrontierGoal g3 = field.goal(a, {Peer{2, b, 100.0}, Peer{3, c, 100.0}});
  EXPECT_EQ(g1.at.x, g2.at.x);
  EXPECT_EQ(g1.at.z, g2.at.z);
  EXPECT_EQ(g1.at.x, g3.at.x);
  EXPECT_EQ(g1.at.z, g3.at.z);
}

TEST(GeodesicGoal, TurnCostPrefersTheFrontierAhead) {
  Map m;
  m.fill(0, 120, 0, 60, kOccupancyUnknown);
  m.fill(0, 120, 180, 240, kOccupancyUnknown);
  PlannerParams p = goal_params();
  p.geodesic.goal_turn_cm = 40.0;
  PotentialPlanner planner(p);
  ASSERT_EQ(planner.set_map(m.view()), "");
  GeodesicField field;
  field.set_map(m.view(), planner.charges(), p.geodesic);
  // 55 cm from the low-z frontier behind, 65 cm from the one ahead: the turn decides.
  EXPECT_GT(field.goal(Pose2{60, 115, M_PI / 2}).at.z, 180.0);
  EXPECT_LT(field.goal(Pose2{60, 115, -M_PI / 2}).at.z, 60.0);
}

TEST(GeodesicGoal, SwitchKeepsTheStraightLineSumUntilAWallBlocksIt) {
  Map m;
  m.fill(0, 120, 124, 240, kOccupancyUnknown);
  PlannerParams p = goal_params();
  p.geodesic.switch_cm = 20.0;
  PotentialPlanner euclid, sw(p);
  ASSERT_EQ(euclid.set_map(m.view()), "");
  ASSERT_EQ(sw.set_map(m.view()), "");
  const Pose2 at{30, 100, 0};
  // No wall: exactly the thesis's sum.
  EXPECT_EQ(sw.plan(at, {}).cell_force.x, euclid.plan(at, {}).cell_force.x);
  EXPECT_EQ(sw.plan(at, {}).cell_force.z, euclid.plan(at, {}).cell_force.z);
  // A found wall across the sum's direction: the goal's path around it instead.
  m.fill(0, 100, 110, 114, kOccupancyMax);
  ASSERT_EQ(euclid.set_map(m.view()), "");
  ASSERT_EQ(sw.set_map(m.view()), "");
  const PlannerResult e = euclid.plan(at, {}), s = sw.plan(at, {});
  EXPECT_GT(e.cell_force.z, 2 * std::fabs(e.cell_force.x)) << "the sum pulls into the wall";
  EXPECT_GT(s.cell_force.x, std::fabs(s.cell_force.z)) << "heading " << s.heading;
}

TEST(GeodesicGoal, NoGoalWhenEverythingIsExploredAndBadParametersAreRefused) {
  Map m;  // all free
  PotentialPlanner planner(goal_params());
  ASSERT_EQ(planner.set_map(m.view()), "");
  GeodesicField field;
  field.set_map(m.view(), planner.charges(), planner.params().geodesic);
  EXPECT_FALSE(field.goal(Pose2{60, 120, 0}).found);
  EXPECT_FALSE(planner.plan(Pose2{60, 120, 0}, {}).has_force);
  for (auto set : std::vector<void (*)(GeodesicParams&)>{
           [](GeodesicParams& g) { g.goal_force = -1; }, [](GeodesicParams& g) { g.sum_weight = -0.5; },
           [](GeodesicParams& g) { g.goal_min_charge = 1.5; }, [](GeodesicParams& g) { g.goal_turn_cm = NAN; },
           [](GeodesicParams& g) { g.goal_spread_cm = -1; }, [](GeodesicParams& g) { g.switch_cm = INFINITY; }}) {
    GeodesicParams g;
    set(g);
    EXPECT_NE(validate(g), "");
  }
}

namespace {

// The switch's scene: unexplored cells at z 120..124 beyond a found wall at z 110..114 across
// x 0..100; a robot at z 100 has the wall 10 cm along its straight pull, one at z 80 30 cm.
Map switch_scene() {
  Map m;
  m.fill(0, 120, 124, 240, kOccupancyUnknown);
  m.fill(0, 100, 110, 114, kOccupancyMax);
  return m;
}

ControllerParams switch_controller(double hold_s, double release_cm) {
  ControllerParams c;
  c.planner = goal_params();
  c.planner.geodesic.switch_cm = 20.0;
  c.planner.geodesic.hold_s = hold_s;
  c.planner.geodesic.release_cm = release_cm;
  c.stuck.enabled = false;
  return c;
}

PlannerResult step_at(HybridController& c, const Pose2& at, double t, const MapView* map = nullptr) {
  ControllerInputs in;
  in.pose = at;
  in.map = map;
  in.time_s = t;
  const ControllerOutputs out = c.step(in);
  EXPECT_EQ(out.mode, Mode::kPlanner) << "t " << t;
  return out.plan;
}

}  // namespace

TEST(GeodesicSwitch, HoldKeepsTheGoalForItsTimeAfterTheWallStopsBlocking) {
  Map m = switch_scene();
  const MapView v = m.view();
  HybridController c(switch_controller(2.0, 0.0));
  const Pose2 near{30, 100, 0}, far{30, 80, 0};
  const PlannerResult blocked = step_at(c, near, 10.0, &v);
  EXPECT_TRUE(blocked.blocked);
  EXPECT_TRUE(blocked.geodesic);
  // 30 cm from the wall the straight pull is clear, but for 2 s after the last blocked step
  // the goal's pull (around the wall's end, +x) stays.
  for (double t : {10.1, 11.0, 11.9}) {
    const PlannerResult held = step_at(c, far, t);
    EXPECT_FALSE(held.blocked) << t;
    EXPECT_TRUE(held.geodesic) << t;
    EXPECT_GT(held.cell_force.x, std::fabs(held.cell_force.z)) << t;
  }
  const PlannerResult clear = step_at(c, far, 12.0);
  EXPECT_FALSE(clear.geodesic);
  EXPECT_GT(clear.cell_force.z, 2 * std::fabs(clear.cell_force.x)) << "the thesis's sum again";
  // A new blocked step restarts the hold from its own time.
  EXPECT_TRUE(step_at(c, near, 20.0).geodesic);
  EXPECT_TRUE(step_at(c, far, 21.5).geodesic);
  EXPECT_FALSE(step_at(c, far, 22.1).geodesic);
  // reset() forgets the hold.
  EXPECT_TRUE(step_at(c, near, 30.0).geodesic);
  c.reset();
  EXPECT_FALSE(step_at(c, far, 30.1).geodesic);
}

TEST(GeodesicSwitch, ReleaseDistanceKeepsTheGoalWhileTheWallIsWithinIt) {
  Map m = switch_scene();
  PlannerParams p = goal_params();
  p.geodesic.switch_cm = 20.0;
  p.geodesic.release_cm = 40.0;
  PotentialPlanner planner(p);
  ASSERT_EQ(planner.set_map(m.view()), "");
  const Pose2 far{30, 80, 0}, farther{30, 65, 0};
  // Entering needs the wall within switch_cm ...
  EXPECT_FALSE(planner.plan_with_memory(far, {}, {}, SwitchMemory{}).geodesic);
  // ... leaving needs it beyond release_cm.
  SwitchMemory on;
  on.was_geodesic = true;
  EXPECT_TRUE(planner.plan_with_memory(far, {}, {}, on).geodesic);
  EXPECT_FALSE(planner.plan_with_memory(farther, {}, {}, on).geodesic);
  // release_cm 0 is switch_cm.
  p.geodesic.release_cm = 0.0;
  ASSERT_EQ(planner.set_params(p), "");
  ASSERT_EQ(planner.set_map(m.view()), "");
  EXPECT_FALSE(planner.plan_with_memory(far, {}, {}, on).geodesic);
}

TEST(GeodesicSwitch, ZeroHysteresisIsBitIdenticalToChoosingAfreshEveryStep) {
  Map m = switch_scene();
  const MapView v = m.view();
  HybridController c(switch_controller(0.0, 0.0));
  PotentialPlanner fresh(switch_controller(0.0, 0.0).planner);
  ASSERT_EQ(fresh.set_map(v), "");
  // Back and forth across the switch's edge (z 88: the wall's block 20 cm away), millimetres apart.
  double t = 0.0;
  int flips = 0;
  bool last = false;
  for (int k = 0; k < 200; ++k) {
    const Pose2 at{30.0 + 0.05 * k, 86.0 + ((k * 7) % 11) * 0.4, 0.01 * k};
    const PlannerResult a = step_at(c, at, t, k == 0 ? &v : nullptr);
    const PlannerResult b = fresh.plan(at, {});
    EXPECT_EQ(a.geodesic, b.geodesic) << k;
    EXPECT_EQ(a.force.x, b.force.x) << k;
    EXPECT_EQ(a.force.z, b.force.z) << k;
    EXPECT_EQ(a.heading, b.heading) << k;
    flips += k > 0 && a.geodesic != last;
    last = a.geodesic;
    t += 0.1;
  }
  EXPECT_GT(flips, 4) << "the scene must cross the switch's edge for the comparison to mean anything";
}

TEST(GeodesicSwitch, BadHysteresisSettingsAreRefused) {
  for (auto set : std::vector<void (*)(GeodesicParams&)>{
           [](GeodesicParams& g) { g.hold_s = -0.1; }, [](GeodesicParams& g) { g.hold_s = NAN; },
           [](GeodesicParams& g) { g.hold_s = INFINITY; }, [](GeodesicParams& g) { g.release_cm = NAN; },
           [](GeodesicParams& g) { g.switch_cm = 20; g.release_cm = 10; },
           [](GeodesicParams& g) { g.release_cm = -1; }}) {
    GeodesicParams g;
    set(g);
    EXPECT_NE(validate(g), "");
  }
  GeodesicParams ok;
  ok.switch_cm = 20;
  ok.hold_s = 3;
  ok.release_cm = 20;
  EXPECT_EQ(validate(ok), "");
  ControllerParams c = switch_controller(-1.0, 0.0);
  EXPECT_THROW(HybridController{c}, std::invalid_argument);
  EXPECT_NE(validate(c).find("hold_s"), std::string::npos);
}

namespace {

// Two small unexplored patches (16 x 12 cm: the goal blocks of each lie within 15 cm of one
// another, one goal area), one near a robot at z 60, one at the high-z end.
Map small_and_far_patches() { return patches(52, 68, 18, 30, 214, 226); }

ControllerParams give_up_controller(double give_up_s) {
  ControllerParams c;
  c.planner = goal_params();  // switch_cm 0: the goal every step
  c.planner.geodesic.give_up_s = give_up_s;
  c.planner.geodesic.give_up_radius_cm = 20.0;
  c.planner.geodesic.ban_s = 60.0;
  c.stuck.enabled = false;
  return c;
}

}  // namespace

TEST(GeodesicGoal, BannedPlacesAreNotThisRobotsGoals) {
  Map m = two_patches();
  PotentialPlanner planner(goal_params());
  ASSERT_EQ(planner.set_map(m.view()), "");
  GeodesicField field;
  field.set_map(m.view(), planner.charges(), planner.params().geodesic);
  const Pose2 a{60, 60, 0};
  const FrontierGoal near = field.goal(a);
  ASSERT_TRUE(near.found);
  EXPECT_LE(near.at.z, 30.0);
  // Every goal block of the low patch lies within 20 cm of one of these places: none is left.
  const std::vector<Vec2> banned{{50, 20}, {70, 20}, {50, 5}, {70, 5}};
  const FrontierGoal other = field.goal(a, {}, banned);
  ASSERT_TRUE(other.found);
  EXPECT_GE(other.at.z, 210.0);
  // A ban 20 cm away from every goal block leaves the choice alone.
  EXPECT_EQ(field.goal(a, {}, {Vec2{10, 120}}).at.z, near.at.z);
}

TEST(GeodesicGoal, NoGoalSumPullsLikeTheThesisWhenTheMapLeavesNoGoalReachable) {
  Map m;
  m.fill(0, 120, 124, 240, kOccupancyUnknown);
  m.fill(0, 120, 110, 114, kOccupancyMax);  // a found wall across the whole arena: no path
  PlannerParams p = goal_params();
  p.geodesic.switch_cm = 20.0;
  PotentialPlanner euclid, none(p);
  p.geodesic.no_goal_sum = true;
  PotentialPlanner sum(p);
  for (PotentialPlanner* q : {&euclid, &none, &sum}) ASSERT_EQ(q->set_map(m.view()), "");
  const Pose2 at{30, 100, M_PI / 2};
  const PlannerResult e = euclid.plan(at, {}), n = none.plan(at, {}), s = sum.plan(at, {});
  EXPECT_TRUE(n.blocked && n.geodesic && !n.goal_found);
  EXPECT_FALSE(n.has_force) << "no goal, no sum: nothing pulls";
  EXPECT_TRUE(s.blocked && !s.geodesic && !s.goal_found);
  EXPECT_EQ(s.cell_force.x, e.cell_force.x);
  EXPECT_EQ(s.cell_force.z, e.cell_force.z);
  // With a goal reachable the option changes nothing.
  m.fill(100, 120, 110, 114, 0);  // a gap at x > 100
  ASSERT_EQ(none.set_map(m.view()), "");
  ASSERT_EQ(sum.set_map(m.view()), "");
  const PlannerResult n2 = none.plan(at, {}), s2 = sum.plan(at, {});
  EXPECT_TRUE(s2.goal_found);
  EXPECT_EQ(s2.cell_force.x, n2.cell_force.x);
  EXPECT_EQ(s2.cell_force.z, n2.cell_force.z);
}

TEST(GeodesicGiveUp, AGoalAreaPursuedForGiveUpSecondsIsLeftForBanSeconds) {
  Map m = small_and_far_patches();
  const MapView v = m.view();
  HybridController c(give_up_controller(10.0));
  const Pose2 at{60, 60, -M_PI / 2};   // facing the low patch; held there (a robot that never gets in)
  double t = 0.0;
  for (; t < 9.9; t += 0.5) {
    const PlannerResult r = step_at(c, at, t, t == 0.0 ? &v : nullptr);
    ASSERT_TRUE(r.goal_found);
    EXPECT_LE(r.goal.z, 30.0) << t;
  }
  EXPECT_EQ(c.goals_given_up(), 0u);
  step_at(c, at, t);                  // 10 s on it: given up
  EXPECT_EQ(c.goals_given_up(), 1u);
  const double banned_at = t;
  for (t += 0.5; t < banned_at + 9.9; t += 0.5) {
    const PlannerResult r = step_at(c, at, t);
    ASSERT_TRUE(r.goal_found);
    ASSERT_GE(r.goal.z, 210.0) << "the far patch while the near one is banned, t " << t;
  }
  // Held in place, it gives the far one up too after its 10 s; then nothing is left to it ...
  for (; t < banned_at + 11.0; t += 0.5) step_at(c, at, t);
  EXPECT_EQ(c.goals_given_up(), 2u);
  for (; t < banned_at + 59.9; t += 0.5) ASSERT_FALSE(step_at(c, at, t).goal_found) << t;
  // ... until the first ban ends: the near patch is the goal again, its clock afresh.
  const PlannerResult back = step_at(c, at, banned_at + 60.5);
  ASSERT_TRUE(back.goal_found);
  EXPECT_LE(back.goal.z, 30.0);
  EXPECT_EQ(c.goals_given_up(), 2u);
  // reset() forgets bans and areas.
  c.reset();
  EXPECT_EQ(c.goals_given_up(), 0u);
}

TEST(GeodesicGiveUp, VisitsAddUpButTheTimeAwayDoesNot) {
  Map m = small_and_far_patches();
  const MapView v = m.view();
  HybridController c(give_up_controller(10.0));
  const Pose2 at{60, 60, -M_PI / 2};
  // Four visits of 3 s, 30 s apart (the robot loops away between them): 4 x 3 = 12 s >= 10.
  double t = 0.0;
  bool first = true;
  for (int visit = 0; visit < 4; ++visit, t += 30.0) {
    EXPECT_EQ(c.goals_given_up(), 0u) << "visit " << visit;
    for (double s = 0.0; s <= 3.0; s += 0.5) {
      step_at(c, at, t + s, first ? &v : nullptr);
      first = false;
    }
  }
  EXPECT_EQ(c.goals_given_up(), 1u);
  // Off by default: the same visits give nothing up.
  HybridController off(give_up_controller(0.0));
  for (double s = 0.0; s < 100.0; s += 0.5) step_at(off, at, s, s == 0.0 ? &v : nullptr);
  EXPECT_EQ(off.goals_given_up(), 0u);
}

TEST(GeodesicGiveUp, BadSettingsAreRefused) {
  for (auto set : std::vector<void (*)(GeodesicParams&)>{
           [](GeodesicParams& g) { g.give_up_s = -1; }, [](GeodesicParams& g) { g.give_up_s = NAN; },
           [](GeodesicParams& g) { g.give_up_radius_cm = 0; }, [](GeodesicParams& g) { g.ban_s = 0; },
           [](GeodesicParams& g) { g.ban_s = INFINITY; }}) {
    GeodesicParams g;
    set(g);
    EXPECT_NE(validate(g), "");
  }
}
