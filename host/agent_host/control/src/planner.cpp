// Potential-field planner: charge plane from the map, cell sum through a kernel, peer
// repulsion and payload terms, heading from atan2 (thesis eq. 4-9..4-11, Appendix C).
#include "agent_host/control/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "planner_kernel.hpp"

namespace agent_host::control {

std::string validate(const PlannerParams& p) {
  auto finite = [](double v) { return std::isfinite(v); };
  if (!finite(p.agent_charge) || p.agent_charge <= 0) return "agent_charge must be > 0";
  if (!finite(p.mu1) || !finite(p.mu2) || !finite(p.mu3)) return "mu1..mu3 must be finite";
  if (!finite(p.distance_exponent) || p.distance_exponent < 0 || p.distance_exponent > 8)
    return "distance_exponent must be in [0, 8]";
  if (!finite(p.min_r2) || p.min_r2 <= 0) return "min_r2 must be > 0";
  if (std::isnan(p.cell_force_clamp)) return "cell_force_clamp must not be NaN";
  if (std::string e = validate(p.geodesic); !e.empty()) return e;
  return validate(p.charge);
}

bool avx2_kernel_available() {
#if defined(AGENT_CONTROL_HAVE_AVX2_KERNEL) && (defined(__GNUC__) || defined(__clang__))
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
#else
  return false;
#endif
}

PotentialPlanner::PotentialPlanner(PlannerParams params) {
  if (std::string e = validate(params); !e.empty()) throw std::invalid_argument("planner: " + e);
  params_ = std::move(params);
  table_ = charge_table(params_.charge);
}

std::string PotentialPlanner::set_params(const PlannerParams& params) {
  std::string err = validate(params);
  if (!err.empty()) return err;
  params_ = params;
  table_ = charge_table(params_.charge);
  return {};
}

std::string PotentialPlanner::set_map(const MapView& map) {
  std::string err = map.validate();
  if (!err.empty()) return err;
  const std::size_t n = map.cells();
  const std::uint8_t* occ = map.occupancy;
  const std::uint8_t* vis = params_.charge.visit_gating ? map.visits : nullptr;
  const int cov = map.coverage_count;
  const ChargeCurve curve = params_.charge.curve;
  use_levels_ = false;
  charge_stale_ = false;
#if defined(AGENT_CONTROL_HAVE_AVX2_KERNEL)
  const bool simd = kernel_ != PlannerKernel::kPortable && avx2_kernel_available();
  if (simd && curve == ChargeCurve::kTent) {
    level_.resize(n);
    level_scale_ = static_cast<float>(params_.charge.q_max * 2.0 / kOccupancyMax);  // as charge_table
    const int top = detail::tent_levels_avx2(occ, vis, cov, static_cast<long>(n), level_.data());
    max_charge_ = level_scale_ * static_cast<float>(top);
    use_levels_ = true;
    charge_stale_ = true;
    charge_.clear();
  } else if (simd && curve == ChargeCurve::kQuadratic) {
    charge_.resize(n);
    const double c = params_.charge.q_max * 4.0 / (double(kOccupancyMax) * kOccupancyMax);
    max_charge_ = detail::charge_plane_avx2(occ, vis, cov, true, static_cast<float>(c),
                                            static_cast<long>(n), charge_.data());
  } else
#endif
  {
    // eq. 4-11 gating: no charge once V > n (visit counts saturate at 255 on the bus).
    charge_.resize(n);
    float* out = charge_.data();
    float m = 0.0f;
    for (std::size_t k = 0; k < n; ++k) {
      const float v = (vis != nullptr && vis[k] > cov) ? 0.0f : table_[occ[k]];
      out[k] = v;
      m = std::max(m, v);
    }
    max_charge_ = m;
  }
  rows_ = map.rows;
  cols_ = map.cols;
  cell_size_ = map.cell_size;
  origin_x_ = map.origin_x;
  origin_z_ = map.origin_z;
  if (params_.geodesic.enabled) geodesic_.set_map(map, charges(), params_.geodesic);
  return {};
}

const std::vector<float>& PotentialPlanner::charges() const {
  if (charge_stale_) {
    charge_.resize(level_.size());
    for (std::size_t k = 0; k < level_.size(); ++k) charge_[k] = level_scale_ * static_cast<float>(level_[k]);
    charge_stale_ = false;
  }
  return charge_;
}

PlannerKernel PotentialPlanner::active_kernel() const {
  const double k = params_.distance_exponent;
  const bool integer_k = k == std::floor(k);
  if (kernel_ == PlannerKernel::kPortable || !integer_k || !avx2_kernel_available())
    return PlannerKernel::kPortable;
  return PlannerKernel::kAvx2;
}

Vec2 PotentialPlanner::cell_sum(const Pose2& self) const {
  if (!has_map() || max_charge_ <= 0.0f) return {};
  const double k = params_.distance_exponent;
  const double scale = params_.agent_charge * params_.mu1;
  const double clamp = params_.cell_force_clamp > 0 ? params_.cell_force_clamp
                                                    : std::numeric_limits<double>::infinity();
  // Per-thread scratch: plan() is const and may run on several threads at once.
  thread_local std::vector<float> scratch;
  scratch.resize(static_cast<std::size_t>(rows_) + 3 * static_cast<std::size_t>(cols_));
  float* dx = scratch.data();
  float* dz = dx + rows_;
  float* dz2 = dz + cols_;
  float* hdz2 = dz2 + cols_;
  for (int i = 0; i < rows_; ++i) dx[i] = static_cast<float>(origin_x_ + (i + 0.5) * cell_size_ - self.x);
  const float kh = 0.5f * static_cast<float>((k == std::floor(k) ? k : 0.0) + 1.0);
  for (int j = 0; j < cols_; ++j) {
    dz[j] = static_cast<float>(origin_z_ + (j + 0.5) * cell_size_ - self.z);
    dz2[j] = dz[j] * dz[j];
    hdz2[j] = kh * dz2[j];
  }

  detail::KernelInput in;
  if (use_levels_) {
    in.level = level_.data();
    in.scale = static_cast<float>(scale * level_scale_);
  } else {
    in.charge = charge_.data();
    in.scale = static_cast<float>(scale);
  }
  in.rows = rows_;
  in.cols = cols_;
  in.dx = dx;
  in.dz = dz;
  in.dz2 = dz2;
  in.hdz2 = hdz2;
  in.clamp = static_cast<float>(clamp);
  in.min_r2 = static_cast<float>(params_.min_r2);
  in.exponent = k == std::floor(k) ? static_cast<int>(k) : -1;
  in.exponent_real = k;

  // Radius beyond which no cell term can reach the clamp (|component| <= scale q_max / r^k)
  // and |r|^2 exceeds its floor; a small margin covers float rounding.
  const double peak = std::fabs(scale) * max_charge_;
  double radius = std::sqrt(params_.min_r2);
  bool all_near = false;
  if (std::isfinite(clamp) && peak > clamp) {
    if (k > 0) radius = std::max(radius, std::pow(peak / clamp, 1.0 / k));
    else all_near = true;
  }
  radius = radius * 1.001 + 1e-3;
  auto index_range = [&](double centre, double origin, int n, int& lo, int& hi) {
    const double a = std::floor((centre - radius - origin) / cell_size_ - 0.5);
    const double b = std::ceil((centre + radius - origin) / cell_size_ - 0.5) + 1.0;
    lo = static_cast<int>(std::clamp(a, 0.0, double(n)));
    hi = static_cast<int>(std::clamp(b, 0.0, double(n)));
  };
  const int cols8 = cols_ & ~7;
  if (all_near) {
    in.near_r0 = 0;
    in.near_r1 = rows_;
    in.near_c0 = 0;
    in.near_c1 = cols8;
  } else {
    index_range(self.x, origin_x_, rows_, in.near_r0, in.near_r1);
    int c0, c1;
    index_range(self.z, origin_z_, cols_, c0, c1);
    in.near_c0 = std::min(c0 & ~7, cols8);
    in.near_c1 = std::min((c1 + 7) & ~7, cols8);
    if (in.near_c1 < in.near_c0) in.near_c1 = in.near_c0;
  }

  detail::KernelSums s;
#if defined(AGENT_CONTROL_HAVE_AVX2_KERNEL)
  if (active_kernel() == PlannerKernel::kAvx2) s = detail::cell_sum_avx2(in);
  else s = detail::cell_sum_portable(in);
#else
  s = detail::cell_sum_portable(in);
#endif
  return {s.fx, s.fz};
}

PlannerResult PotentialPlanner::plan(const Pose2& self, const std::vector<Peer>& peers,
                                     const std::vector<Vec2>& payload_forces) const {
  return plan_with_memory(self, peers, payload_forces, SwitchMemory{});
}

PlannerResult PotentialPlanner::plan_with_memory(const Pose2& self, const std::vector<Peer>& peers,
                                                 const std::vector<Vec2>& payload_forces,
                                                 const SwitchMemory& memory) const {
  PlannerResult r;
  if (!std::isfinite(self.x) || !std::isfinite(self.z)) return r;
  // The straight-line sum, unless the geodesic terms replace it (always, or with switch_cm
  // when a known wall lies across its direction).
  const GeodesicParams& gp = params_.geodesic;
  const bool field = gp.enabled && geodesic_.ready();
  bool geodesic = field;
  if (!field || gp.switch_cm > 0) {
    r.cell_force = cell_sum(self);
    if (field) {
      const double reach = memory.was_geodesic && gp.release_cm > gp.switch_cm ? gp.release_cm : gp.switch_cm;
      r.blocked = geodesic_.blocked(self, r.cell_force, reach);
      geodesic = r.blocked || memory.hold;
    }
  }
  if (geodesic) {
    r.geodesic = true;
    r.cell_force = {};
    if (gp.sum_weight > 0) {
      const Vec2 g = geodesic_.pull(self, params_.distance_exponent, peers);
      const double scale = params_.agent_charge * params_.mu1 * gp.sum_weight;
      r.cell_force = {scale * g.x, scale * g.z};
    }
    if (gp.goal_force > 0) {
      const FrontierGoal goal =
          memory.banned ? geodesic_.goal(self, peers, *memory.banned) : geodesic_.goal(self, peers);
      const double wx = goal.waypoint.x - self.x, wz = goal.waypoint.z - self.z;
      const double len = std::hypot(wx, wz);
      r.goal_found = goal.found;
      r.goal = goal.at;
      if (goal.found && len > 1e-9) {
        r.cell_force.x += gp.goal_force * wx / len;
        r.cell_force.z += gp.goal_force * wz / len;
      } else if (!goal.found && gp.no_goal_sum && gp.sum_weight <= 0) {
        // No goal the known map lets this robot reach (the fill can close a passage): the
        // thesis's straight pull, not the peers' push alone.
        r.geodesic = false;
        r.cell_force = cell_sum(self);
      }
    }
  }

  const double k = params_.distance_exponent;
  for (const Peer& peer : peers) {
    const double rx = peer.pose.x - self.x;
    const double rz = peer.pose.z - self.z;
    if (!std::isfinite(rx) || !std::isfinite(rz) || !std::isfinite(peer.charge)) continue;
    const double r2 = std::max(rx * rx + rz * rz, params_.min_r2);
    const double f = params_.mu2 * params_.agent_charge * peer.charge * std::pow(r2, -0.5 * (k + 1.0));
    r.agent_force.x -= f * rx;  // subtracted: like charges repel
    r.agent_force.z -= f * rz;
  }
  for (const Vec2& p : payload_forces) {
    if (!std::isfinite(p.x) || !std::isfinite(p.z)) continue;
    r.payload_force.x += params_.mu3 * p.x;
    r.payload_force.z += params_.mu3 * p.z;
  }
  r.force.x = r.cell_force.x + r.agent_force.x + r.payload_force.x;
  r.force.z = r.cell_force.z + r.agent_force.z + r.payload_force.z;
  r.has_force = r.force.x != 0.0 || r.force.z != 0.0;
  r.heading = std::atan2(r.force.z, r.force.x);
  return r;
}

}  // namespace agent_host::control
