// The hybrid controller of thesis section 4.3, one step at a time: safety checks, Braitenberg
// avoidance while an IR reading is above threshold, otherwise the potential-field planner and
// heading control; camera detections become target observations. Beyond the thesis (on in the
// default configuration, off in controller_preset("thesis")): lack-of-progress detection and
// escapes (stuck_detector.hpp, escape.hpp), a turn on the spot at walls met head-on, the
// frontier goal around known walls, and turns that keep the cruise speed.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "agent_host/control/braitenberg.hpp"
#include "agent_host/control/escape.hpp"
#include "agent_host/control/heading_control.hpp"
#include "agent_host/control/map_view.hpp"
#include "agent_host/control/planner.hpp"
#include "agent_host/control/stuck_detector.hpp"
#include "agent_host/control/target_detector.hpp"

namespace agent_host::control {

// Values as in protocol/bus.md telemetry.
enum class Mode : std::uint8_t { kIdle = 0, kPlanner = 1, kAvoid = 2, kSafetyStop = 3, kDone = 4, kEscape = 5 };
enum class LinkState : std::uint8_t { kDown = 0, kUp = 1, kReconnecting = 2 };
enum StopReason : std::uint16_t {
  kStopNone = 0,
  kStopPoseStale = 1,
  kStopLinkDown = 2,
  kStopRunComplete = 4,
  kStopNoMap = 8,
};

// The default configuration's planner: the thesis's (PlannerParams{}) while no known wall lies
// within 20 cm along its pull, else the pull toward this robot's frontier goal along the
// shortest path, the goals shared out among the robots (geodesic.hpp; control/README.md).
inline PlannerParams default_planner_params() {
  PlannerParams p;
  p.geodesic.enabled = true;
  p.geodesic.switch_cm = 20.0;
  p.geodesic.goal_force = 100.0;
  p.geodesic.sum_weight = 0.0;
  return p;
}

// The default configuration's heading control: the thesis's bang-bang rule with its wheel
// difference of 50 steps/s (the same turn rate), shifted up so the centre keeps the 200 steps/s
// cruise while it turns (225/175; the thesis's 200/150 runs it at 175, and its robots turn in
// most planner steps). The forward speed never exceeds the cruise T* is defined at; the outer
// wheel's 225 steps/s is well inside the e-puck's 1000. control/README.md has the screen.
inline HeadingControlParams default_heading_params() {
  HeadingControlParams h;
  h.turn_outer = 225;
  h.turn_inner = 175;
  return h;
}

struct ControllerParams {
  BraitenbergParams avoidance;
  PlannerParams planner = default_planner_params();
  HeadingControlParams heading = default_heading_params();
  double max_pose_age_s = 0.3;  // own pose older than this stops the robot
  // Mitigation of the wall oscillation the thesis reports (off by default = thesis behaviour):
  // stay in avoidance until every reading is below release_ratio * threshold (hysteresis,
  // 1 = none), then keep driving the avoidance base speeds for avoid_hold_steps more steps.
  double release_ratio = 1.0;   // (0, 1]
  int avoid_hold_steps = 0;     // >= 0
  // Table 1 is left/right symmetric, so an obstacle straight ahead (a wall met head-on, a
  // corner) cancels in the sum and the clamped result is [200, 200]: straight on. When > 0
  // (0 = thesis), an avoidance step whose wheel speeds differ by less than escape_min_diff
  // while a front sensor (ps0 or ps7) is above threshold turns on the spot at this speed
  // (steps/s), away from the side with the larger readings (avoidance_speeds()).
  int escape_turn_speed = 200;  // 0..1000
  int escape_min_diff = 20;     // steps/s
  // Lack of progress -> escape (stuck.enabled false = thesis).
  StuckParams stuck;
  EscapeParams escape;
  // Mission seconds per control step, used only when the inputs carry no time_s.
  double step_period_s = 0.1;
  bool stop_without_map = true; // no map received yet: stop (true) or drive straight (false)
  // Grid that names proximity hit cells until the first map arrives (then the map's own).
  int grid_rows = 120;          // cells along x (arena width / cell)
  int grid_cols = 240;          // cells along z (arena length / cell)
  double grid_cell_cm = 1.0;
};

std::string validate(const ControllerParams& p);

struct ControllerInputs {
  IrReadings ir{};                   // ps0..ps7 this step
  Pose2 pose;                        // own pose, arena frame
  double pose_age_s = 0.0;           // seconds since the pose was measured (mission clock)
  bool pose_valid = true;            // tracking_valid of the pose
  std::vector<Peer> peers;           // other robots' poses and charges
  const MapView* map = nullptr;      // a newly received map, or null to keep the last one
  const std::vector<TargetDetection>* detections = nullptr;  // camera result, if any this step
  std::vector<Vec2> payload_forces;  // P_j of eq. 4-9 (optional)
  LinkState link = LinkState::kUp;
  bool run_complete = false;         // the state server announced completion (sticky)
  double time_s = std::numeric_limits<double>::quiet_NaN();  // mission clock, s (NaN: steps * step_period_s)
};

struct Observation {
  std::uint8_t sensor = 0;  // bus.md: 1 proximity hit, 2 camera target
  std::uint8_t index = 0;   // IR sensor 0..7, camera 0
  double x = 0.0;           // cm, arena frame
  double z = 0.0;
};

struct ControllerOutputs {
  Mode mode = Mode::kIdle;
  WheelSpeeds speeds;              // always within +-1000
  double heading_cmd = 0.0;        // planner heading theta, rad (last valid one)
  std::uint16_t stop_reason = 0;   // StopReason bits
  unsigned obstacle_mask = 0;      // IR sensors above threshold this step
  std::vector<ProximityHit> proximity_hits;
  std::vector<Vec2> camera_targets;  // estimated target centres, arena frame
  std::vector<Observation> observations;  // both of the above, in bus order
  PlannerResult plan;              // valid when mode == kPlanner
  std::string map_error;           // why a given map was refused, if it was
  std::optional<EscapeEvent> escape_event;  // an escape started or ended this step
};

// Named configurations: "default" (ControllerParams{}: thesis controller plus head-on turn,
// stuck detection and wall-following escape, and the frontier goal around known walls) and
// "thesis" (Appendix C as printed: no escape, no head-on turn, no visit gating, no geodesic
// term). Unknown names return std::nullopt.
std::optional<ControllerParams> controller_preset(const std::string& name);
const std::vector<std::string>& controller_preset_names();

class HybridController {
 public:
  // Throws std::invalid_argument when validate(params) finds a problem.
  explicit HybridController(ControllerParams params = {});
  const ControllerParams& params() const { return params_; }
  std::string set_params(const ControllerParams& params);

  ControllerOutputs step(const ControllerInputs& in);

  const PotentialPlanner& planner() const { return planner_; }
  PotentialPlanner& planner() { return planner_; }
  std::uint64_t steps() const { return steps_; }
  bool done() const { return done_; }
  std::uint32_t escapes() const { return escapes_; }  // escapes started since construction/reset
  bool escaping() const { return escape_.active(); }
  // Goal areas given up since construction/reset (geodesic.give_up_s).
  std::uint32_t goals_given_up() const { return goals_given_up_; }
  void reset();

 private:
  ControllerParams params_;
  ControllerOutputs start_escape(double t, const ControllerInputs& in, unsigned bits, ControllerOutputs out);
  PlannerResult plan(double t, const ControllerInputs& in);
  PotentialPlanner planner_;
  MapView grid_;  // geometry only (no planes): last accepted map, or the configured default
  std::uint64_t steps_ = 0;
  bool done_ = false;
  bool avoiding_ = false;
  int hold_left_ = 0;
  double last_heading_ = 0.0;
  bool have_heading_ = false;
  StuckDetector stuck_;
  Escape escape_;
  std::uint32_t escapes_ = 0;
  int repeats_ = 0;                 // escapes in a row near the same place
  Vec2 last_escape_at_{};
  // The planner switch's hysteresis (geodesic.hold_s, release_cm): the last plan's choice and
  // the mission time until which the geodesic terms are held.
  bool was_geodesic_ = false;
  double hold_until_ = -std::numeric_limits<double>::infinity();
  // Giving up goal areas (geodesic.give_up_s): the recent goal areas (where each was first the
  // goal, the time on it so far, its last goal step), and the areas given up with the mission
  // time their ban ends.
  struct GoalArea {
    Vec2 at;
    double time = 0.0, last = 0.0;
  };
  std::vector<GoalArea> areas_;
  std::vector<std::pair<Vec2, double>> bans_;
  std::vector<Vec2> banned_;        // bans_' places this step (scratch)
  std::uint32_t goals_given_up_ = 0;
  void forget_goal_areas();
};

}  // namespace agent_host::control
