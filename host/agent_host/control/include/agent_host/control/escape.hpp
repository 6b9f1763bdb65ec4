// Escape behaviours the hybrid controller runs when the stuck detector fires: wall following
// (the thesis's suggested future work, 4.3) or a random walk. Both report proximity hits like
// avoidance does; both end on their own (duration, or the planner's heading pointing clear).
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include "agent_host/control/braitenberg.hpp"
#include "agent_host/control/heading_control.hpp"
#include "agent_host/control/types.hpp"

namespace agent_host::control {

enum class EscapeKind : std::uint8_t { kWallFollow = 1, kRandomWalk = 2 };
const char* to_string(EscapeKind k);

struct EscapeParams {
  EscapeKind kind = EscapeKind::kWallFollow;
  int speed = 200;                // steps/s, the cruise speed of the thesis
  double min_duration_s = 10.0;   // wall following: never leave earlier (~26 cm along the wall)
  double max_duration_s = 60.0;   // any escape ends by then
  // Wall following ends (after min_duration_s) once the planner heading is within this angle of
  // the direction of travel with the front clear: the obstacle no longer stands between the
  // robot and what attracts it.
  double exit_angle = 1.0471975511965976;  // rad (60 degrees)
  // Stuck again within this distance of the previous escape's start: follow the other side, and
  // double the minimum duration (capped at max_duration_s), so repeated escapes reach further.
  double repeat_radius_cm = 30.0;
  // Wall following keeps the side sensor's reading between these fractions of its avoidance
  // threshold (0.5 and 1.6 of 235 counts: about 5 cm and 2 cm from the sensor).
  double follow_low_ratio = 0.5;
  double follow_high_ratio = 1.6;
  std::uint32_t seed = 1;         // random walk: headings and durations
};

std::string validate(const EscapeParams& p);

// Why and how an escape started or ended (the controller's output, an event on the bus).
struct EscapeEvent {
  bool start = true;          // false: the escape ended
  std::uint32_t count = 0;    // escapes started so far by this controller (this one included)
  unsigned trigger = 0;       // StuckTrigger bits (start)
  EscapeKind kind = EscapeKind::kWallFollow;
  int side = 0;               // wall following: +1 wall on the right, -1 on the left
  double x = 0.0, z = 0.0;    // cm, where it started (start) or ended
  double duration_s = 0.0;    // end: how long it ran
  std::string reason;         // one line, for logs and the bus event
};

class Escape {
 public:
  // Starts an escape at time t. `repeats`: escapes started in a row near this place before
  // this one (0 the first time): wall following then takes the other side and runs longer.
  void start(double t, const Pose2& pose, const IrReadings& ir, double planner_heading, bool have_heading,
             const EscapeParams& p, const BraitenbergParams& av, int repeats);
  bool active() const { return active_; }
  int side() const { return side_; }
  double started_at() const { return t0_; }
  // One step: wheel speeds, or false when the escape is over (the caller plans again).
  bool step(double t, const Pose2& pose, const IrReadings& ir, double planner_heading, bool have_heading,
            const EscapeParams& p, const BraitenbergParams& av, const HeadingControlParams& hc,
            int escape_turn_speed, WheelSpeeds& out);
  void stop() { active_ = false; }
  void reseed(std::uint32_t seed) { rng_.seed(seed); }

 private:
  WheelSpeeds follow(const IrReadings& ir, const EscapeParams& p, const BraitenbergParams& av) const;
  bool active_ = false;
  int side_ = 1;
  double t0_ = 0.0, min_s_ = 0.0, until_ = 0.0;
  double walk_heading_ = 0.0;
  int last_side_ = 1;
  std::mt19937 rng_{1};
};

}  // namespace agent_host::control
