// Cell charge curves (Fig. 10), the quantised lookup table and visit gating (eq. 4-11).
#include <gtest/gtest.h>

#include "agent_host/control/charge.hpp"
#include "agent_host/control/planner.hpp"
#include "planner_testing.hpp"

using namespace agent_host::control;

TEST(Charge, TentPeaksAtUnknownAndVanishesWhenKnown) {
  ChargeParams p;  // tent, q_max 0.25
  EXPECT_DOUBLE_EQ(cell_charge(0.5, p), 0.25);
  EXPECT_DOUBLE_EQ(cell_charge(0.0, p), 0.0);
  EXPECT_DOUBLE_EQ(cell_charge(1.0, p), 0.0);
  EXPECT_DOUBLE_EQ(cell_charge(0.25, p), 0.125);
  EXPECT_DOUBLE_EQ(cell_charge(0.75, p), 0.125);
  const auto t = charge_table(p);
  EXPECT_FLOAT_EQ(t[127], 0.25f);
  EXPECT_FLOAT_EQ(t[0], 0.0f);
  EXPECT_FLOAT_EQ(t[254], 0.0f);
  EXPECT_FLOAT_EQ(t[255], 0.0f);  // invalid level carries no charge
  for (int q = 0; q < 127; ++q) EXPECT_LT(t[q], t[q + 1]);
}

TEST(Charge, QuadraticIsSecondOrderAndAboveTent) {
  ChargeParams tent, quad;
  quad.curve = ChargeCurve::kQuadratic;
  EXPECT_DOUBLE_EQ(cell_charge(0.5, quad), 0.25);
  EXPECT_DOUBLE_EQ(cell_charge(0.25, quad), 0.25 * 0.75);
  for (double pr = 0.05; pr < 1.0; pr += 0.05) EXPECT_GE(cell_charge(pr, quad), cell_charge(pr, tent) - 1e-15);
}

TEST(Charge, CustomTableValidated) {
  ChargeParams p;
  p.curve = ChargeCurve::kCustom;
  EXPECT_NE(validate(p), "");
  p.custom_table.assign(255, 1.0);
  p.custom_table[10] = 3.0;
  EXPECT_EQ(validate(p), "");
  EXPECT_FLOAT_EQ(charge_table(p)[10], 3.0f);
  p.custom_table[3] = -1;
  EXPECT_NE(validate(p), "");
}

TEST(Charge, VisitGatingZeroesCellsVisitedMoreThanN) {
  std::vector<std::uint8_t> occ(4 * 4, 127), vis(16, 0);
  vis[1] = 2;
  vis[2] = 3;
  vis[3] = 255;
  MapView m;
  m.rows = m.cols = 4;
  m.occupancy = occ.data();
  m.visits = vis.data();
  m.coverage_count = 2;
  PotentialPlanner pl;
  ASSERT_EQ(pl.set_map(m), "");
  EXPECT_FLOAT_EQ(pl.charges()[0], 0.25f);  // V = 0 <= n
  EXPECT_FLOAT_EQ(pl.charges()[1], 0.25f);  // V = n
  EXPECT_FLOAT_EQ(pl.charges()[2], 0.0f);   // V > n
  EXPECT_FLOAT_EQ(pl.charges()[3], 0.0f);
  PlannerParams off;
  off.charge.visit_gating = false;
  PotentialPlanner ungated(off);
  ungated.set_map(m);
  EXPECT_FLOAT_EQ(ungated.charges()[3], 0.25f);
}

TEST(Charge, BadMapsAreRefusedAndThePreviousKept) {
  std::vector<std::uint8_t> occ(6, 127);
  MapView m;
  m.rows = 2;
  m.cols = 3;
  m.occupancy = occ.data();
  PotentialPlanner pl;
  ASSERT_EQ(pl.set_map(m), "");
  MapView bad = m;
  bad.cell_size = 0;
  EXPECT_NE(pl.set_map(bad), "");
  bad = m;
  bad.occupancy = nullptr;
  EXPECT_NE(pl.set_map(bad), "");
  bad = m;
  bad.rows = 3000;
  EXPECT_NE(pl.set_map(bad), "");
  EXPECT_EQ(pl.rows(), 2);
  PlannerParams p;
  p.agent_charge = -1;
  EXPECT_NE(pl.set_params(p), "");
  EXPECT_EQ(pl.params().agent_charge, 100.0);
}

TEST(Charge, VectorisedPlaneEqualsLookupTable) {
  std::mt19937 rng(21);
  for (ChargeCurve curve : {ChargeCurve::kTent, ChargeCurve::kQuadratic}) {
    for (int t = 0; t < 10; ++t) {
      auto m = agent_host::control::testing::random_map(rng, 37, 61);  // ragged: not a multiple of 8 cells
      m.occ[5] = 255;                              // invalid level: no charge
      m.view.coverage_count = t % 4;
      PlannerParams p;
      p.charge.curve = curve;
      p.charge.q_max = 0.1 + t;
      PotentialPlanner fast(p), table(p);
      table.set_kernel(PlannerKernel::kPortable);
      ASSERT_EQ(fast.set_map(m.view), "");
      ASSERT_EQ(table.set_map(m.view), "");
      ASSERT_EQ(fast.charges(), table.charges());
      EXPECT_EQ(table.charges()[5], 0.0f);
      const auto lut = charge_table(p.charge);
      for (std::size_t k = 0; k < m.occ.size(); ++k)
        ASSERT_EQ(table.charges()[k], m.visits[k] > m.view.coverage_count ? 0.0f : lut[m.occ[k]]);
    }
  }
}

TEST(Charge, SaturatedVisitCountsAgainstLargeN) {
  // Visits saturate at 255 on the bus: with n >= 255 nothing can be known to exceed n.
  std::vector<std::uint8_t> occ(64, 127), vis(64, 255);
  MapView m;
  m.rows = 8;
  m.cols = 8;
  m.occupancy = occ.data();
  m.visits = vis.data();
  for (int n : {254, 255, 1000}) {
    m.coverage_count = n;
    for (PlannerKernel k : {PlannerKernel::kAuto, PlannerKernel::kPortable}) {
      PotentialPlanner pl;
      pl.set_kernel(k);
      ASSERT_EQ(pl.set_map(m), "");
      EXPECT_FLOAT_EQ(pl.charges()[40], n == 254 ? 0.0f : 0.25f) << "n " << n;
    }
  }
}
