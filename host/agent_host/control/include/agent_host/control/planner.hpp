// Potential-field planner (thesis eq. 4-9, 4-10, 4-11): cells attract by their charge, peers
// repel, payload forces add; heading theta = atan2(F_z, F_x).
//
// Per-cell term (thesis Appendix C): Q_i mu1 q_j r_j / max(|r_j|^2, min_r2)^((k+1)/2), each
// component clamped to [-clamp, clamp]; r_j from the robot to the cell centre, k the distance
// exponent (2 in physics). Per peer: -mu2 Q_i Q_j r_j / max(|r_j|^2, min_r2)^((k+1)/2), not
// clamped (the thesis's code does not clamp it). Payloads: + mu3 P_j.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "agent_host/control/charge.hpp"
#include "agent_host/control/geodesic.hpp"
#include "agent_host/control/map_view.hpp"
#include "agent_host/control/types.hpp"

namespace agent_host::control {

struct PlannerParams {
  double agent_charge = 100.0;     // Q_i, this robot's charge (thesis: 100), > 0
  double mu1 = 1.0;                // cell term coefficient
  double mu2 = 1.0;                // agent term coefficient
  double mu3 = 1.0;                // payload term coefficient
  double distance_exponent = 2.0;  // k in |F| ~ 1/|r|^k, 0..8; integers take the fast kernel
  double min_r2 = 1.0;             // cm^2, floor of |r|^2 (thesis: 1)
  double cell_force_clamp = 2.0;   // per cell and component (thesis: 2); <= 0 disables
  ChargeParams charge;
  GeodesicParams geodesic;        // cells pull along paths around known walls (geodesic.hpp)
};

// Empty when usable, otherwise the first problem found.
std::string validate(const PlannerParams& params);

// Which implementation of the cell sum runs: the portable one (exact float formula, any CPU)
// or the AVX2+FMA one (x86-64 CPUs that report both, checked at run time).
enum class PlannerKernel { kAuto = 0, kPortable = 1, kAvx2 = 2 };
bool avx2_kernel_available();

struct PlannerResult {
  Vec2 force;          // total F_i (eq. 4-9)
  Vec2 cell_force;     // cell term
  Vec2 agent_force;    // peer term (repulsive)
  Vec2 payload_force;  // mu3 sum P_j
  double heading = 0;  // theta = atan2(F_z, F_x), rad (eq. 4-10)
  bool has_force = false;  // false when F is exactly zero (heading then meaningless)
  bool geodesic = false;   // the cell term came from the geodesic field (a known wall lay across the straight one)
  bool blocked = false;    // with switch_cm > 0: a known wall lay across the straight pull this step
  bool goal_found = false; // the geodesic cell term pulled toward a frontier goal this step ...
  Vec2 goal;               // ... the centre of that goal's block, arena frame (for logs and views)
};

// The switch's previous choice (geodesic.hold_s, release_cm), kept by the caller per robot.
struct SwitchMemory {
  bool was_geodesic = false;  // the previous plan's cell term came from the geodesic field
  bool hold = false;          // keep the geodesic terms even with the straight pull clear
  const std::vector<Vec2>* banned = nullptr;  // goal areas this robot gave up (geodesic.give_up_s)
};

class PotentialPlanner {
 public:
  // Throws std::invalid_argument when validate(params) finds a problem.
  explicit PotentialPlanner(PlannerParams params = {});

  const PlannerParams& params() const { return params_; }
  // Replaces the parameters; invalid ones are refused (returns the reason, keeps the old ones).
  std::string set_params(const PlannerParams& params);

  // Converts a map into the cell charge plane (lookup table over occupancy levels, then visit
  // gating against n). Call when a new map arrives; plan() reuses the plane until the next one.
  // Returns an empty string, or why the map was refused (the previous plane is kept).
  std::string set_map(const MapView& map);
  bool has_map() const { return rows_ > 0; }
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  // Charge plane, rows*cols, row-major like the map (cell charge q_j, before Q_i and mu1).
  // With the default tent curve on AVX2 CPUs the plane is kept as byte levels and this float
  // copy is built on first use after each set_map (not thread-safe).
  const std::vector<float>& charges() const;

  // Force and heading for a robot at `self`. Without a map only peers and payloads contribute.
  // Safe to call from several threads at once, but not concurrently with set_map/set_params.
  PlannerResult plan(const Pose2& self, const std::vector<Peer>& peers,
                     const std::vector<Vec2>& payload_forces = {}) const;
  // As plan(), with the switch's previous choice: while memory.was_geodesic a wall within
  // geodesic.release_cm (when set) keeps the geodesic terms, and memory.hold keeps them
  // whatever the straight pull meets. SwitchMemory{} is plan().
  PlannerResult plan_with_memory(const Pose2& self, const std::vector<Peer>& peers,
                                 const std::vector<Vec2>& payload_forces, const SwitchMemory& memory) const;

  void set_kernel(PlannerKernel k) { kernel_ = k; }
  // The kernel plan() uses with the current settings (kAvx2 or kPortable).
  PlannerKernel active_kernel() const;

 private:
  Vec2 cell_sum(const Pose2& self) const;

  PlannerParams params_;
  std::array<float, 256> table_{};
  PlannerKernel kernel_ = PlannerKernel::kAuto;
  int rows_ = 0;
  int cols_ = 0;
  double cell_size_ = 1.0;
  double origin_x_ = 0.0;
  double origin_z_ = 0.0;
  float max_charge_ = 0.0f;
  // Either a float charge plane, or (tent curve, AVX2) tent levels 0..127 with
  // charge = level * level_scale_: a quarter of the memory traffic and no float conversion
  // pass in set_map.
  bool use_levels_ = false;
  float level_scale_ = 0.0f;
  std::vector<std::uint8_t> level_;
  mutable std::vector<float> charge_;
  mutable bool charge_stale_ = false;
  GeodesicField geodesic_;
};

}  // namespace agent_host::control
