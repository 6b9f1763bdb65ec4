// One step of the hybrid controller (thesis 4.3): safety, avoidance, planning, camera targets.
#include "agent_host/control/hybrid_controller.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace agent_host::control {

std::string validate(const ControllerParams& p) {
  if (std::string e = validate(p.planner); !e.empty()) return "planner: " + e;
  if (std::string e = validate(p.heading); !e.empty()) return "heading: " + e;
  const auto& a = p.avoidance;
  for (int k = 0; k < kNumIr; ++k)
    if (!std::isfinite(a.beta_cm[k]) || a.beta_cm[k] < 0) return "avoidance: beta_cm must be >= 0";
  for (const auto& row : a.weights)
    for (double w : row)
      if (!std::isfinite(w)) return "avoidance: weights must be finite";
  if (a.clamp_min > a.clamp_max) return "avoidance: clamp_min must not exceed clamp_max";
  if (!std::isfinite(p.max_pose_age_s) || p.max_pose_age_s < 0) return "max_pose_age_s must be >= 0";
  if (!(p.release_ratio > 0 && p.release_ratio <= 1)) return "release_ratio must be in (0, 1]";
  if (p.avoid_hold_steps < 0) return "avoid_hold_steps must be >= 0";
  if (p.escape_turn_speed < 0 || p.escape_turn_speed > kMaxWheelSpeed)
    return "escape_turn_speed must be in [0, 1000]";
  if (p.escape_min_diff < 0) return "escape_min_diff must be >= 0";
  if (p.grid_rows <= 0 || p.grid_cols <= 0 || p.grid_rows > kMaxMapSide ||
      p.grid_cols > kMaxMapSide || !(p.grid_cell_cm > 0) || !std::isfinite(p.grid_cell_cm))
    return "grid_rows/grid_cols must be in 1..2048 and grid_cell_cm > 0";
  return {};
}

namespace {
MapView default_grid(const ControllerParams& p) {
  MapView g;
  g.rows = p.grid_rows;
  g.cols = p.grid_cols;
  g.cell_size = p.grid_cell_cm;
  return g;
}
}  // namespace

HybridController::HybridController(ControllerParams params) {
  if (std::string e = validate(params); !e.empty()) throw std::invalid_argument(e);
  params_ = std::move(params);
  planner_.set_params(params_.planner);
  grid_ = default_grid(params_);
}

std::string HybridController::set_params(const ControllerParams& params) {
  std::string e = validate(params);
  if (!e.empty()) return e;
  params_ = params;
  planner_.set_params(params_.planner);
  if (!planner_.has_map()) grid_ = default_grid(params_);
  return {};
}

void HybridController::reset() {
  steps_ = 0;
  done_ = false;
  avoiding_ = false;
  hold_left_ = 0;
  have_heading_ = false;
  last_heading_ = 0.0;
}

ControllerOutputs HybridController::step(const ControllerInputs& in) {
  ControllerOutputs out;
  ++steps_;
  if (in.map != nullptr) {
    out.map_error = planner_.set_map(*in.map);
    if (out.map_error.empty()) {
      grid_ = *in.map;
      grid_.occupancy = nullptr;  // the caller's planes are not ours to keep
      grid_.visits = nullptr;
    }
  }
  if (in.run_complete) done_ = true;
  out.heading_cmd = last_heading_;
  if (done_) {
    out.mode = Mode::kDone;
    out.stop_reason = kStopRunComplete;
    return out;
  }

  std::uint16_t reason = 0;
  if (in.link != LinkState::kUp) reason |= kStopLinkDown;
  const bool pose_ok = in.pose_valid && std::isfinite(in.pose.x) && std::isfinite(in.pose.z) &&
                       std::isfinite(in.pose.heading) && in.pose_age_s <= params_.max_pose_age_s;
  if (!pose_ok) reason |= kStopPoseStale;  // also catches a NaN age
  if (reason != 0) {
    // No observations either: with a stale pose the cells they name would be wrong.
    out.mode = Mode::kSafetyStop;
    out.stop_reason = reason;
    avoiding_ = false;
    hold_left_ = 0;
    return out;
  }

  // (1) Local collision avoidance while any reading is above its threshold.
  const auto& av = params_.avoidance;
  const unsigned trigger = obstacle_mask(in.ir, av);
  const unsigned held = avoiding_ ? obstacle_mask(in.ir, av, params_.release_ratio) : 0u;
  out.obstacle_mask = trigger;
  if (trigger != 0 || held != 0) {
    out.mode = Mode::kAvoid;
    out.speeds = braitenberg_speeds(in.ir, av, trigger != 0 ? 1.0 : params_.release_ratio);
    const bool front = (trigger & 0x81u) != 0;  // ps0 or ps7
    if (params_.escape_turn_speed > 0 && front &&
        std::abs(out.speeds.left - out.speeds.right) < params_.escape_min_diff) {
      const int right = in.ir[0] + in.ir[1] + in.ir[2] + in.ir[3];
      const int left = in.ir[4] + in.ir[5] + in.ir[6] + in.ir[7];
      const int v = params_.escape_turn_speed;
      out.speeds = left > right ? clamp_speeds(v, -v) : clamp_speeds(-v, v);  // turn away
    }
    out.proximity_hits = proximity_hits(in.pose, trigger, av, grid_);
    avoiding_ = true;
    hold_left_ = params_.avoid_hold_steps;
  } else if (hold_left_ > 0) {
    --hold_left_;  // mitigation: drive clear of the wall before planning again
    out.mode = Mode::kAvoid;
    out.speeds = braitenberg_speeds(in.ir, av);
    avoiding_ = false;
  } else {
    avoiding_ = false;
    // (2) Potential-field planning toward theta.
    if (!planner_.has_map() && params_.stop_without_map) {
      out.mode = Mode::kSafetyStop;
      out.stop_reason = kStopNoMap;
    } else {
      out.plan = planner_.plan(in.pose, in.peers, in.payload_forces);
      if (out.plan.has_force) {
        last_heading_ = out.plan.heading;
        have_heading_ = true;
      }
      const double theta = have_heading_ ? last_heading_ : in.pose.heading;
      out.speeds = heading_control(theta, in.pose.heading, params_.heading);
      out.mode = Mode::kPlanner;
    }
  }
  out.heading_cmd = last_heading_;

  // (3) Camera targets, reported from the current pose.
  if (in.detections != nullptr) {
    for (const TargetDetection& d : *in.detections) {
      const Vec2 c = target_centre(in.pose, d);
      if (std::isfinite(c.x) && std::isfinite(c.z)) out.camera_targets.push_back(c);
    }
  }
  for (const ProximityHit& h : out.proximity_hits)
    out.observations.push_back({1, static_cast<std::uint8_t>(h.sensor), h.x, h.z});
  for (const Vec2& c : out.camera_targets) out.observations.push_back({2, 0, c.x, c.z});
  out.speeds = clamp_speeds(out.speeds.left, out.speeds.right);
  return out;
}

}  // namespace agent_host::control
