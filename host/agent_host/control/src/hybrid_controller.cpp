// One step of the hybrid controller (thesis 4.3): safety, avoidance, planning, camera targets;
// and, beyond the thesis, lack-of-progress detection with an escape behaviour.
#include "agent_host/control/hybrid_controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace agent_host::control {

std::string validate(const ControllerParams& p) {
  if (std::string e = validate(p.planner); !e.empty()) return "planner: " + e;
  if (std::string e = validate(p.heading); !e.empty()) return "heading: " + e;
  if (std::string e = validate(p.stuck); !e.empty()) return "stuck: " + e;
  if (std::string e = validate(p.escape); !e.empty()) return "escape: " + e;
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
  if (!(p.step_period_s > 0) || !std::isfinite(p.step_period_s)) return "step_period_s must be > 0";
  if (p.grid_rows <= 0 || p.grid_cols <= 0 || p.grid_rows > kMaxMapSide ||
      p.grid_cols > kMaxMapSide || !(p.grid_cell_cm > 0) || !std::isfinite(p.grid_cell_cm))
    return "grid_rows/grid_cols must be in 1..2048 and grid_cell_cm > 0";
  return {};
}

std::optional<ControllerParams> controller_preset(const std::string& name) {
  ControllerParams p;
  if (name == "default") return p;
  if (name == "thesis") {
    p.escape_turn_speed = 0;
    p.stuck.enabled = false;
    p.planner.charge.visit_gating = false;  // Appendix C: charge from occupancy alone
    p.planner.geodesic = GeodesicParams{};  // the straight-line sum of eq. 4-9 only
    p.heading = HeadingControlParams{};     // Appendix C's 200/150 turn
    return p;
  }
  return std::nullopt;
}

const std::vector<std::string>& controller_preset_names() {
  static const std::vector<std::string> names{"default", "thesis"};
  return names;
}

namespace {
MapView default_grid(const ControllerParams& p) {
  MapView g;
  g.rows = p.grid_rows;
  g.cols = p.grid_cols;
  g.cell_size = p.grid_cell_cm;
  return g;
}

bool same_geometry(const MapView& a, const MapView& b) {
  return a.rows == b.rows && a.cols == b.cols && a.cell_size == b.cell_size && a.origin_x == b.origin_x &&
         a.origin_z == b.origin_z;
}

std::string fixed(double v, int digits = 1) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}
}  // namespace

HybridController::HybridController(ControllerParams params) {
  if (std::string e = validate(params); !e.empty()) throw std::invalid_argument(e);
  params_ = std::move(params);
  planner_.set_params(params_.planner);
  grid_ = default_grid(params_);
  stuck_.configure(params_.stuck, grid_);
  escape_.reseed(params_.escape.seed);
}

std::string HybridController::set_params(const ControllerParams& params) {
  std::string e = validate(params);
  if (!e.empty()) return e;
  params_ = params;
  planner_.set_params(params_.planner);
  if (!planner_.has_map()) grid_ = default_grid(params_);
  stuck_.configure(params_.stuck, grid_);
  escape_.stop();
  escape_.reseed(params_.escape.seed);
  was_geodesic_ = false;
  hold_until_ = -std::numeric_limits<double>::infinity();
  forget_goal_areas();
  return {};
}

void HybridController::forget_goal_areas() {
  areas_.clear();
  bans_.clear();
  banned_.clear();
  goals_given_up_ = 0;
}

void HybridController::reset() {
  steps_ = 0;
  done_ = false;
  avoiding_ = false;
  hold_left_ = 0;
  have_heading_ = false;
  last_heading_ = 0.0;
  stuck_.configure(params_.stuck, grid_);
  escape_.stop();
  escape_.reseed(params_.escape.seed);
  escapes_ = 0;
  repeats_ = 0;
  was_geodesic_ = false;
  hold_until_ = -std::numeric_limits<double>::infinity();
  forget_goal_areas();
}

PlannerResult HybridController::plan(double t, const ControllerInputs& in) {
  SwitchMemory memory;
  memory.was_geodesic = was_geodesic_;
  memory.hold = t < hold_until_;
  const GeodesicParams& gp = params_.planner.geodesic;
  if (gp.give_up_s > 0) {
    bans_.erase(std::remove_if(bans_.begin(), bans_.end(), [t](const auto& b) { return b.second <= t; }),
                bans_.end());
    banned_.clear();
    for (const auto& b : bans_) banned_.push_back(b.first);
    memory.banned = &banned_;
  }
  PlannerResult r = planner_.plan_with_memory(in.pose, in.peers, in.payload_forces, memory);
  if (r.blocked) hold_until_ = t + gp.hold_s;
  was_geodesic_ = r.geodesic;
  if (gp.give_up_s > 0 && r.goal_found) {
    // Time on goal steps is counted per area (within give_up_radius_cm of where it was first
    // the goal), gaps of the thesis's sum up to kGoalGapS included, over every visit: a robot
    // that loops away and comes back to the same sliver adds up. An area not the goal for
    // ban_s is forgotten.
    constexpr double kGoalGapS = 5.0;
    areas_.erase(std::remove_if(areas_.begin(), areas_.end(),
                                [&](const GoalArea& a) { return !(t - a.last >= 0 && t - a.last <= gp.ban_s); }),
                 areas_.end());
    GoalArea* near = nullptr;
    double best = gp.give_up_radius_cm;
    for (GoalArea& a : areas_) {
      const double d = std::hypot(r.goal.x - a.at.x, r.goal.z - a.at.z);
      if (d <= best) best = d, near = &a;
    }
    if (near == nullptr) {
      areas_.push_back({r.goal, 0.0, t});
    } else {
      if (t - near->last <= kGoalGapS) near->time += t - near->last;
      near->last = t;
      if (near->time >= gp.give_up_s) {
        bans_.push_back({near->at, t + gp.ban_s});
        ++goals_given_up_;
        *near = areas_.back();
        areas_.pop_back();
      }
    }
  }
  return r;
}

ControllerOutputs HybridController::start_escape(double t, const ControllerInputs& in, unsigned bits,
                                                 ControllerOutputs out) {
  const auto& ep = params_.escape;
  const bool near_last = escapes_ > 0 && std::hypot(in.pose.x - last_escape_at_.x, in.pose.z - last_escape_at_.z) <
                                             ep.repeat_radius_cm;
  repeats_ = near_last ? repeats_ + 1 : 0;
  escape_.start(t, in.pose, in.ir, last_heading_, have_heading_, ep, params_.avoidance, repeats_);
  ++escapes_;
  last_escape_at_ = {in.pose.x, in.pose.z};
  EscapeEvent ev;
  ev.start = true;
  ev.count = escapes_;
  ev.trigger = bits;
  ev.kind = ep.kind;
  ev.side = ep.kind == EscapeKind::kWallFollow ? escape_.side() : 0;
  ev.x = in.pose.x;
  ev.z = in.pose.z;
  std::string why;
  const auto& sp = params_.stuck;
  if (bits & kStuckNoNewCells)
    why += std::to_string(stuck_.last_new_cells()) + " new cells in " + fixed(sp.window_s, 0) + " s";
  if (bits & kStuckNoDisplacement)
    why += (why.empty() ? "" : ", ") + fixed(stuck_.last_displacement_cm()) + " cm moved in " +
           fixed(sp.displacement_window_s, 0) + " s";
  if (bits & kStuckRepeatedAvoidance)
    why += (why.empty() ? "" : ", ") + fixed(stuck_.last_avoid_fraction() * 100, 0) + " % avoiding in " +
           fixed(sp.avoid_window_s, 0) + " s";
  ev.reason = "escape " + std::to_string(escapes_) + " " + to_string(ep.kind) +
              (ev.side ? (ev.side > 0 ? " (wall on the right)" : " (wall on the left)") : "") + " at (" +
              fixed(in.pose.x) + ", " + fixed(in.pose.z) + ") cm: stuck, " + stuck_trigger_names(bits) + " (" + why +
              ")" + (repeats_ ? ", repeat " + std::to_string(repeats_) : "");
  out.escape_event = std::move(ev);
  stuck_.reset();
  return out;
}

ControllerOutputs HybridController::step(const ControllerInputs& in) {
  ControllerOutputs out;
  ++steps_;
  if (in.map != nullptr) {
    out.map_error = planner_.set_map(*in.map);
    if (out.map_error.empty()) {
      const bool moved = !same_geometry(grid_, *in.map);
      grid_ = *in.map;
      grid_.occupancy = nullptr;  // the caller's planes are not ours to keep
      grid_.visits = nullptr;
      if (moved) stuck_.configure(params_.stuck, grid_);
    }
  }
  if (in.run_complete) done_ = true;
  out.heading_cmd = last_heading_;
  if (done_) {
    out.mode = Mode::kDone;
    out.stop_reason = kStopRunComplete;
    escape_.stop();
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
    stuck_.reset();  // standing still for safety is not being stuck
    escape_.stop();
    return out;
  }
  const double t = std::isfinite(in.time_s) ? in.time_s : static_cast<double>(steps_) * params_.step_period_s;

  const auto& av = params_.avoidance;
  const unsigned trigger = obstacle_mask(in.ir, av);
  out.obstacle_mask = trigger;
  bool escaped_now = false;
  if (escape_.active()) {
    // The planner's heading each step: the wall follower leaves when it points clear.
    if (planner_.has_map()) {
      out.plan = plan(t, in);
      if (out.plan.has_force) {
        last_heading_ = out.plan.heading;
        have_heading_ = true;
      }
    }
    const double t0 = escape_.started_at();
    if (escape_.step(t, in.pose, in.ir, last_heading_, have_heading_, params_.escape, av, params_.heading,
                     params_.escape_turn_speed, out.speeds)) {
      out.mode = Mode::kEscape;
      out.proximity_hits = proximity_hits(in.pose, trigger, av, grid_);
      stuck_.update(t, in.pose, false);  // keeps the own-cell count; the window restarts after
      escaped_now = true;
    } else {
      EscapeEvent ev;
      ev.start = false;
      ev.count = escapes_;
      ev.kind = params_.escape.kind;
      ev.x = in.pose.x;
      ev.z = in.pose.z;
      ev.duration_s = t - t0;
      ev.reason = "escape " + std::to_string(escapes_) + " ended after " + fixed(ev.duration_s) + " s at (" +
                  fixed(in.pose.x) + ", " + fixed(in.pose.z) + ") cm";
      out.escape_event = std::move(ev);
      stuck_.reset();
      avoiding_ = false;
      hold_left_ = 0;
    }
  }

  if (!escaped_now) {
    // (1) Local collision avoidance while any reading is above its threshold.
    const unsigned held = avoiding_ ? obstacle_mask(in.ir, av, params_.release_ratio) : 0u;
    if (trigger != 0 || held != 0) {
      out.mode = Mode::kAvoid;
      out.speeds = avoidance_speeds(in.ir, av, trigger != 0 ? 1.0 : params_.release_ratio,
                                    params_.escape_turn_speed, params_.escape_min_diff);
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
        out.plan = plan(t, in);
        if (out.plan.has_force) {
          last_heading_ = out.plan.heading;
          have_heading_ = true;
        }
        const double theta = have_heading_ ? last_heading_ : in.pose.heading;
        out.speeds = heading_control(theta, in.pose.heading, params_.heading);
        out.mode = Mode::kPlanner;
      }
    }
    // (2b) Lack of progress: start an escape (it drives from the next step on).
    if (params_.stuck.enabled && out.mode != Mode::kSafetyStop && !out.escape_event) {
      const unsigned bits = stuck_.update(t, in.pose, out.mode == Mode::kAvoid);
      if (bits != 0) out = start_escape(t, in, bits, std::move(out));
    } else if (out.mode == Mode::kSafetyStop) {
      stuck_.reset();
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
