// The planner's kernels (portable and AVX2) agree with a double-precision evaluation of the
// eq. 4-9 cell sum on random maps, poses and exponents, including ragged column counts.
#include <gtest/gtest.h>

#include "agent_host/control/planner.hpp"
#include "planner_testing.hpp"

using namespace agent_host::control;
using agent_host::control::testing::random_map;
using agent_host::control::testing::reference_cell_force;

namespace {
void expect_close(const Vec2& a, const Vec2& b, double rel) {
  const double scale = std::max({std::hypot(b.x, b.z), 1e-9});
  EXPECT_NEAR(a.x, b.x, rel * scale);
  EXPECT_NEAR(a.z, b.z, rel * scale);
}
}  // namespace

TEST(PlannerKernels, MatchReferenceOnRandomMaps) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int shapes[][2] = {{120, 240}, {37, 53}, {64, 7}, {9, 100}};
  const double exponents[] = {2.0, 1.0, 3.0, 0.0, 5.0, 1.5};
  const double charges[] = {0.25, 5.0, 0.005};
  int cases = 0;
  for (auto& sh : shapes)
    for (double k : exponents)
      for (double qmax : charges) {
        auto m = random_map(rng, sh[0], sh[1], u(rng) < 0.5 ? 1.0 : 2.0);
        PlannerParams p;
        p.distance_exponent = k;
        p.charge.q_max = qmax;
        p.charge.curve = u(rng) < 0.5 ? ChargeCurve::kTent : ChargeCurve::kQuadratic;
        PotentialPlanner pl(p);
        ASSERT_EQ(pl.set_map(m.view), "");
        // inside, on the border and outside the mapped area
        const Pose2 s{u(rng) * m.view.rows * m.view.cell_size * 1.4 - 10,
                      u(rng) * m.view.cols * m.view.cell_size * 1.4 - 10, 0.0};
        const Vec2 ref = reference_cell_force(pl, m.view, s);
        pl.set_kernel(PlannerKernel::kPortable);
        expect_close(pl.plan(s, {}).cell_force, ref, 1e-5);
        if (avx2_kernel_available()) {
          pl.set_kernel(PlannerKernel::kAvx2);
          expect_close(pl.plan(s, {}).cell_force, ref, 1e-5);
        }
        ++cases;
      }
  EXPECT_EQ(cases, 72);
}

TEST(PlannerKernels, AutoPicksAvx2WhenTheCpuHasIt) {
  PotentialPlanner pl;
  EXPECT_EQ(pl.active_kernel(), avx2_kernel_available() ? PlannerKernel::kAvx2 : PlannerKernel::kPortable);
  PlannerParams p;
  p.distance_exponent = 1.5;  // non-integer exponents take the portable kernel
  ASSERT_EQ(pl.set_params(p), "");
  EXPECT_EQ(pl.active_kernel(), PlannerKernel::kPortable);
}
