// Keeps this host's offset to the state server's mission clock current (protocol/bus.md, "Clock
// offset"): one exchange per wall second on its own thread (a query must not run on the control
// loop or on a zenoh callback), and pose ages corrected by it, so hosts need not have
// synchronised clocks. Logs when the offset becomes known, unknown or drifting.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "agent_host/bus/bus.hpp"
#include "clock_offset.hpp"
#include "log.hpp"
#include "mission_clock.hpp"

namespace agent_host::app {

class ClockSync {
 public:
  // Starts the exchanges at once; `session` and `clock` must outlive this object.
  ClockSync(const agent::bus::Session& session, const MissionClock& clock, const std::string& prefix,
            uint16_t robot_id, RejectCounter& rejects);
  ~ClockSync();
  ClockSync(const ClockSync&) = delete;
  ClockSync& operator=(const ClockSync&) = delete;

  // Server clock minus this host's (s): the last estimate, 0 until there is one.
  double offset() const;
  // A local mission time on the server's clock: the stamps this host publishes.
  double to_server(double local) const { return local + offset(); }
  // Age (mission s, >= 0) of a pose stamped on the server's machine at `stamp`, now = local
  // mission time. A pose from the future beyond the offset's uncertainty is counted (future_pose).
  double pose_age(double now, double stamp);
  OffsetStatus status(double now) const;
  // "+2.500s rtt 0.8ms ok" / "unknown": for the status line.
  std::string describe(double now) const;

 private:
  void loop();
  void exchange();
  void report(double now);

  const agent::bus::Session& session_;
  const MissionClock& clock_;
  const std::string key_;
  const uint16_t robot_id_;
  RejectCounter& rejects_;
  mutable std::mutex mu_;
  OffsetEstimator estimator_;
  bool known_ = false;           // some estimate was ever had
  OffsetSample last_{};          // the last estimate
  OffsetStatus reported_ = OffsetStatus::Ok;
  bool reported_any_ = false;
  uint32_t seq_ = 0;
  std::string last_error_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace agent_host::app
