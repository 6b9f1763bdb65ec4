// The observations an agent host published that the state server has not acknowledged yet
// (protocol/bus.md "Observation acknowledgement"). Zenoh's reliability ends at the rendezvous:
// what is published while the state server is down, or before the session is linked again,
// reaches no one although the put succeeds. So every observation is kept here, with its
// original bytes, until an acknowledgement on <p>/ack/obs/<id> covers it, and the ones still
// unacknowledged after the resend interval are due to be published again, unchanged.
// Thread-safe: acknowledgements arrive on the bus thread, the control loop sends and resends.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "log.hpp"

namespace agent_host::app {

struct ObsOutboxOptions {
  std::size_t capacity = 512;     // observations kept; the oldest is dropped (counted, logged) beyond
  double resend_after_s = 2.0;    // mission s an observation waits for its acknowledgement
  std::size_t max_resends = 8;    // published again per call of due() (one per control step)
};

class ObsOutbox {
 public:
  ObsOutbox(std::uint16_t robot_id, std::uint32_t epoch, ObsOutboxOptions opts = {});

  // An observation (seq of our epoch, its encoded bytes) was published at mission time now.
  void sent(std::uint32_t seq, std::vector<std::uint8_t> bytes, double now);
  // An acknowledgement payload from the bus: a malformed one, or one for another robot, is
  // rejected and counted in `rejects` (by reason); one for another epoch of ours is
  // ignored. Removes what it covers.
  void on_ack(const std::uint8_t* data, std::size_t size, RejectCounter& rejects);
  // The payloads to publish again now: unacknowledged for resend_after_s, oldest first, at
  // most max_resends; their clock restarts.
  std::vector<std::vector<std::uint8_t>> due(double now);

  struct Counts {
    std::size_t pending = 0;       // published, not acknowledged
    std::uint64_t acked = 0;       // removed by an acknowledgement
    std::uint64_t resent = 0;      // publications again
    std::uint64_t dropped = 0;     // the outbox was full: given up unacknowledged (may be lost)
    std::uint64_t acks = 0;        // acknowledgements taken
  };
  Counts counts() const;

 private:
  struct Entry {
    std::uint32_t seq;
    std::vector<std::uint8_t> bytes;
    double last_sent;
  };
  std::uint16_t robot_id_;
  std::uint32_t epoch_;
  ObsOutboxOptions opts_;
  mutable std::mutex mu_;
  std::deque<Entry> q_;   // in publication order
  Counts c_;
};

}  // namespace agent_host::app
