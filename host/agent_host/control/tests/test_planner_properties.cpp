// Properties of the potential-field planner (eq. 4-9, 4-10) over many seeded random maps:
// symmetry, charge scaling, attraction to unknown regions, peer repulsion, the per-cell clamp.
#include <gtest/gtest.h>

#include "agent_host/control/planner.hpp"
#include "planner_testing.hpp"

using namespace agent_host::control;
using namespace agent_host::control::testing;

namespace {
constexpr int kMaps = 40;

// Point-symmetric about the centre of cell (rows/2, cols/2) (odd sizes).
OwnedMap symmetric_map(std::mt19937& rng, int rows, int cols) {
  OwnedMap m = random_map(rng, rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      const std::size_t a = std::size_t(i) * cols + j, b = std::size_t(rows - 1 - i) * cols + (cols - 1 - j);
      m.occ[b] = m.occ[a];
      m.visits[b] = m.visits[a];
    }
  return m;
}
}  // namespace

TEST(PlannerProperties, SymmetricMapGivesZeroForce) {
  std::mt19937 rng(7);
  for (int t = 0; t < kMaps; ++t) {
    auto m = symmetric_map(rng, 121, 241);
    PotentialPlanner pl;
    ASSERT_EQ(pl.set_map(m.view), "");
    const Pose2 s{60.5, 120.5, 0.0};
    // peers symmetric about the robot cancel too
    const std::vector<Peer> peers{{1, {40.0, 100.0, 0}, 100}, {2, {81.0, 141.0, 0}, 100}};
    const PlannerResult r = pl.plan(s, peers);
    const double scale = reference_abs_sum(pl, m.view, s);
    EXPECT_LT(std::hypot(r.cell_force.x, r.cell_force.z), 1e-5 * scale) << "map " << t;
    EXPECT_LT(std::hypot(r.agent_force.x, r.agent_force.z), 1e-9);
  }
}

TEST(PlannerProperties, ScalingEveryChargeKeepsHeading) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int t = 0; t < kMaps; ++t) {
    auto m = random_map(rng, 120, 240);
    const Pose2 s{u(rng) * 120, u(rng) * 240, 0};
    const std::vector<Peer> base_peers{{1, {u(rng) * 120, u(rng) * 240, 0}, 100},
                                       {2, {u(rng) * 120, u(rng) * 240, 0}, 100}};
    PlannerParams p;
    p.cell_force_clamp = 0;  // the clamp is an absolute bound: it is scaled with c^2 below
    PotentialPlanner ref(p);
    ref.set_map(m.view);
    const double h0 = ref.plan(s, base_peers).heading;
    for (double c : {0.01, 3.7, 100.0}) {
      PlannerParams q = p;
      q.agent_charge *= c;
      q.charge.q_max *= c;
      std::vector<Peer> peers = base_peers;
      for (Peer& pe : peers) pe.charge *= c;
      PotentialPlanner pl(q);
      pl.set_map(m.view);
      EXPECT_NEAR(wrap_angle(pl.plan(s, peers).heading - h0), 0.0, 1e-5) << "map " << t << " c " << c;
      q.cell_force_clamp = 2.0 * c * c;  // clamp(c^2 x, c^2 L) = c^2 clamp(x, L)
      PlannerParams clamped = p;
      clamped.cell_force_clamp = 2.0;
      PotentialPlanner a(clamped), b(q);
      a.set_map(m.view);
      b.set_map(m.view);
      EXPECT_NEAR(wrap_angle(b.plan(s, peers).heading - a.plan(s, base_peers).heading), 0.0, 1e-5);
    }
  }
}

TEST(PlannerProperties, LoneUnknownRegionAttracts) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> ri(5, 114), rj(5, 234);
  for (int t = 0; t < kMaps; ++t) {
    OwnedMap m = random_map(rng, 120, 240);
    std::fill(m.occ.begin(), m.occ.end(), 0);  // everything known free...
    const int ci = ri(rng), cj = rj(rng);
    for (int i = ci - 3; i <= ci + 3; ++i)
      for (int j = cj - 3; j <= cj + 3; ++j) m.occ[std::size_t(i) * 240 + j] = 127;  // ...but a blob
    Pose2 s;
    do {
      s = {double(ri(rng)) + 0.3, double(rj(rng)) + 0.8, 0};
    } while (std::hypot(s.x - (ci + 0.5), s.z - (cj + 0.5)) < 15);
    m.view.visits = nullptr;
    PotentialPlanner pl;
    pl.set_map(m.view);
    const PlannerResult r = pl.plan(s, {});
    ASSERT_TRUE(r.has_force);
    const double dx = ci + 0.5 - s.x, dz = cj + 0.5 - s.z, d = std::hypot(dx, dz);
    const double off = std::acos((r.force.x * dx + r.force.z * dz) / (d * std::hypot(r.force.x, r.force.z)));
    EXPECT_LE(off, std::asin(std::min(1.0, 3.5 * std::sqrt(2.0) / d))) << "map " << t;
    EXPECT_NEAR(wrap_angle(r.heading - std::atan2(r.force.z, r.force.x)), 0.0, 1e-12);
  }
}

TEST(PlannerProperties, PeerRepelsAlongTheLineBetween) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int t = 0; t < kMaps; ++t) {
    PotentialPlanner pl;  // no map: only the peer acts
    const Pose2 s{u(rng) * 120, u(rng) * 240, u(rng) * 6};
    const Peer peer{1, {u(rng) * 120, u(rng) * 240, 0}, 100};
    const PlannerResult r = pl.plan(s, {peer});
    const double dx = peer.pose.x - s.x, dz = peer.pose.z - s.z;
    const double d2 = std::max(dx * dx + dz * dz, 1.0);
    EXPECT_NEAR(r.force.x, -100.0 * 100.0 * dx / std::pow(d2, 1.5), 1e-9 * (1 + std::fabs(r.force.x)));
    EXPECT_NEAR(r.force.z, -100.0 * 100.0 * dz / std::pow(d2, 1.5), 1e-9 * (1 + std::fabs(r.force.z)));
    EXPECT_LT(r.force.x * dx + r.force.z * dz, 0.0);  // away from the peer
  }
}

TEST(PlannerProperties, ClampBoundsEachCell) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  for (int t = 0; t < kMaps; ++t) {
    OwnedMap m = random_map(rng, 40, 40);
    std::fill(m.occ.begin(), m.occ.end(), 0);
    m.occ[20 * 40 + 20] = 127;  // one charged cell, centre (20.5, 20.5)
    m.view.visits = nullptr;
    PlannerParams p;
    p.charge.q_max = 10.0;  // Q q = 1000: the clamp binds up to ~22 cm away
    PotentialPlanner pl(p);
    pl.set_map(m.view);
    const Pose2 s{20.5 + u(rng) * 4, 20.5 + u(rng) * 4, 0};
    const PlannerResult r = pl.plan(s, {});
    EXPECT_LE(std::fabs(r.cell_force.x), 2.0 + 1e-6);
    EXPECT_LE(std::fabs(r.cell_force.z), 2.0 + 1e-6);
    const double rx = 20.5 - s.x, rz = 20.5 - s.z, r2 = std::max(rx * rx + rz * rz, 1.0);
    const double g = 100.0 * 10.0 / std::pow(r2, 1.5);
    EXPECT_NEAR(r.cell_force.x, std::clamp(g * rx, -2.0, 2.0), 1e-4);
    EXPECT_NEAR(r.cell_force.z, std::clamp(g * rz, -2.0, 2.0), 1e-4);
  }
}

TEST(PlannerProperties, DistanceExponentSetsTheFalloff) {
  OwnedMap m;
  m.occ.assign(100 * 100, 0);
  m.occ[50 * 100 + 50] = 127;
  m.view.rows = m.view.cols = 100;
  m.view.occupancy = m.occ.data();
  for (double k : {1.0, 2.0, 3.0, 2.5}) {
    PlannerParams p;
    p.distance_exponent = k;
    PotentialPlanner pl(p);
    pl.set_map(m.view);
    const Pose2 s{50.5 - 30.0, 50.5, 0};  // 30 cm away along +x: no clamp at this range
    EXPECT_NEAR(pl.plan(s, {}).cell_force.x, 100.0 * 0.25 / std::pow(30.0, k), 1e-5 / std::pow(30.0, k - 2));
  }
}
