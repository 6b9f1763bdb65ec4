// The mission clock of protocol/bus.md: mission = origin + (wall - origin) * scale, anchored on
// the monotonic clock so wall-clock steps do not move it (same as mas_protocol/clock.py).
// Test hook: MAS_CLOCK_SKEW_S (s, default 0) is added to the wall clock it starts from, to play a
// host whose clock is off (tests/netns; a time namespace cannot move CLOCK_REALTIME).
#pragma once

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>

namespace agent_host::app {

// Invariant: scale > 0; now() never decreases.
class MissionClock {
 public:
  using Steady = std::chrono::steady_clock;

  MissionClock(double scale, std::optional<double> origin)
      : scale_(scale), wall0_(unix_now()), mono0_(Steady::now()), origin_(origin.value_or(wall0_)) {}

  double scale() const { return scale_; }
  double origin() const { return origin_; }
  double wall() const { return wall0_ + std::chrono::duration<double>(Steady::now() - mono0_).count(); }
  // Mission time, s.
  double now() const { return origin_ + (wall() - origin_) * scale_; }
  // Wall-clock (steady) duration of a mission interval.
  Steady::duration to_wall(double mission_seconds) const {
    return std::chrono::duration_cast<Steady::duration>(std::chrono::duration<double>(mission_seconds / scale_));
  }

 private:
  static double unix_now() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() + skew();
  }
  static double skew() {
    const char* env = std::getenv("MAS_CLOCK_SKEW_S");
    if (env == nullptr || *env == '\0') return 0.0;
    char* end = nullptr;
    const double v = std::strtod(env, &end);
    if (*end != '\0' || !std::isfinite(v))
      throw std::invalid_argument(std::string("MAS_CLOCK_SKEW_S must be a number of seconds, got '") + env + "'");
    return v;
  }
  double scale_;
  double wall0_;
  Steady::time_point mono0_;
  double origin_;
};

}  // namespace agent_host::app
