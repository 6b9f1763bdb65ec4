// Frame convention of protocol/frames.md: heading from +x toward +z, sensor rays at
// phi + theta_p, IR headings, wrapping and the cell lookup of the occupancy grid.
#include <gtest/gtest.h>

#include <cmath>

#include "agent_host/control/geometry.hpp"
#include "agent_host/control/map_view.hpp"

using namespace agent_host::control;

TEST(Frames, ForwardIsCosSinOfHeading) {
  const Pose2 p{10.0, 20.0, kPi / 2};  // facing +z
  const Vec2 f = ray_point(p, 0.0, 5.0);
  EXPECT_NEAR(f.x, 10.0, 1e-12);
  EXPECT_NEAR(f.z, 25.0, 1e-12);
}

TEST(Frames, SensorRayAddsBodyAngleToHeading) {
  // eq. 2-9/2-10: x_p = x + beta cos(theta_p + phi), z_p = z + beta sin(theta_p + phi)
  const Pose2 p{50.0, 100.0, 0.3};
  for (int k = 0; k < kNumIr; ++k) {
    const double th = ir_heading_rad(k);
    const Vec2 e = ray_point(p, th, 6.5);
    EXPECT_NEAR(e.x, 50.0 + 6.5 * std::cos(th + 0.3), 1e-12);
    EXPECT_NEAR(e.z, 100.0 + 6.5 * std::sin(th + 0.3), 1e-12);
  }
}

TEST(Frames, IrHeadingsMatchTable) {
  const double deg[] = {-17, -46, -90, -151, 151, 90, 46, 17};
  for (int k = 0; k < kNumIr; ++k) EXPECT_NEAR(ir_heading_rad(k), deg[k] * kPi / 180, 1e-12);
  // Robot facing +x: the right-hand sensor ps2 looks toward -z, the left ps5 toward +z.
  const Pose2 p{60, 120, 0};
  EXPECT_LT(ray_point(p, ir_heading_rad(2), 5).z, 120 - 4.9);
  EXPECT_GT(ray_point(p, ir_heading_rad(5), 5).z, 120 + 4.9);
  // Front sensors look forward (+x), the back ones backward.
  EXPECT_GT(ray_point(p, ir_heading_rad(0), 5).x, 64);
  EXPECT_LT(ray_point(p, ir_heading_rad(3), 5).x, 56);
}

TEST(Frames, WrapAngleRange) {
  for (double a = -20; a < 20; a += 0.37) {
    const double w = wrap_angle(a);
    EXPECT_GE(w, -kPi);
    EXPECT_LT(w, kPi);
    EXPECT_NEAR(std::cos(w), std::cos(a), 1e-9);
    EXPECT_NEAR(std::sin(w), std::sin(a), 1e-9);
  }
  EXPECT_EQ(wrap_angle(kPi), -kPi);
}

TEST(Frames, CellOfFollowsGridConvention) {
  MapView g;
  g.rows = 120;
  g.cols = 240;
  int i = -1, j = -1;
  ASSERT_TRUE(g.cell_of(0.0, 0.0, i, j));
  EXPECT_EQ(i, 0);
  EXPECT_EQ(j, 0);
  ASSERT_TRUE(g.cell_of(119.99, 239.99, i, j));
  EXPECT_EQ(i, 119);
  EXPECT_EQ(j, 239);
  EXPECT_FALSE(g.cell_of(120.0, 10.0, i, j));
  EXPECT_FALSE(g.cell_of(-0.01, 10.0, i, j));
  EXPECT_DOUBLE_EQ(g.centre_x(3), 3.5);
  EXPECT_DOUBLE_EQ(g.centre_z(7), 7.5);
}

TEST(IrCalibration, BetaFromThreshold) {
  EXPECT_DOUBLE_EQ(ir_distance_cm(235), 3.0);
  EXPECT_DOUBLE_EQ(ir_beta_cm(235), 6.5);
  EXPECT_NEAR(ir_distance_cm((384 + 235) / 2.0), 2.5, 1e-9);
  EXPECT_DOUBLE_EQ(ir_distance_cm(5000), 0.0);
  EXPECT_DOUBLE_EQ(ir_distance_cm(10), 7.0);
  // Monotone: a stronger return means a closer object.
  for (int v = 70; v < 4000; v += 13) EXPECT_GE(ir_distance_cm(v), ir_distance_cm(v + 13));
}
