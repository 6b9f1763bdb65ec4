// Test helpers for the planner: seeded random maps and a plain double-precision evaluation of
// the eq. 4-9 cell sum that the kernels are checked against.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "agent_host/control/planner.hpp"

namespace agent_host::control::testing {

struct OwnedMap {
  std::vector<std::uint8_t> occ;
  std::vector<std::uint8_t> visits;
  MapView view;
};

// Random map: cells free, unknown, occupied or in between, with random visit counts.
inline OwnedMap random_map(std::mt19937& rng, int rows, int cols, double cell = 1.0) {
  OwnedMap m;
  m.occ.resize(static_cast<std::size_t>(rows) * cols);
  m.visits.resize(m.occ.size());
  std::uniform_int_distribution<int> level(0, 254), kind(0, 3), vis(0, 4);
  for (std::size_t k = 0; k < m.occ.size(); ++k) {
    const int t = kind(rng);
    m.occ[k] = static_cast<std::uint8_t>(t == 0 ? 0 : t == 1 ? 127 : t == 2 ? 254 : level(rng));
    m.visits[k] = static_cast<std::uint8_t>(vis(rng));
  }
  m.view.rows = rows;
  m.view.cols = cols;
  m.view.cell_size = cell;
  m.view.occupancy = m.occ.data();
  m.view.visits = m.visits.data();
  m.view.coverage_count = 2;
  return m;
}

// eq. 4-9 cell term evaluated cell by cell in double from the planner's own charge plane.
inline Vec2 reference_cell_force(const PotentialPlanner& pl, const MapView& m, const Pose2& s) {
  const PlannerParams& p = pl.params();
  const double clamp = p.cell_force_clamp > 0 ? p.cell_force_clamp : INFINITY;
  Vec2 f;
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j) {
      const double q = pl.charges()[static_cast<std::size_t>(i) * m.cols + j];
      const double rx = m.centre_x(i) - s.x, rz = m.centre_z(j) - s.z;
      const double r2 = std::max(rx * rx + rz * rz, p.min_r2);
      const double g = p.agent_charge * p.mu1 * q * std::pow(r2, -0.5 * (p.distance_exponent + 1));
      f.x += std::clamp(g * rx, -clamp, clamp);
      f.z += std::clamp(g * rz, -clamp, clamp);
    }
  return f;
}

}  // namespace agent_host::control::testing

namespace agent_host::control::testing {

// Sum of |term| over cells (x and z together): the scale a cancelling sum is compared with.
inline double reference_abs_sum(const PotentialPlanner& pl, const MapView& m, const Pose2& s) {
  const PlannerParams& p = pl.params();
  double a = 0;
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j) {
      const double q = pl.charges()[static_cast<std::size_t>(i) * m.cols + j];
      const double rx = m.centre_x(i) - s.x, rz = m.centre_z(j) - s.z;
      const double r2 = std::max(rx * rx + rz * rz, p.min_r2);
      const double g = p.agent_charge * p.mu1 * q * std::pow(r2, -0.5 * (p.distance_exponent + 1));
      a += std::min(std::fabs(g * rx), 2.0) + std::min(std::fabs(g * rz), 2.0);
    }
  return a;
}

}  // namespace agent_host::control::testing
