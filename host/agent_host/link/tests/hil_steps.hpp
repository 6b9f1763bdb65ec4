// Helpers of the HIL link tests: link options for a PtyRobot and a control-step loop that
// also counts the steps a loaded machine started late.
#pragma once

#include <chrono>
#include <string>
#include <thread>

#include "agent_host/link/link.hpp"

using namespace std::chrono_literals;

namespace agent::link::testing {

// stream: false exercises the polling path (what stock firmware gets) against our firmware.
inline LinkOptions opts(const std::string& dev, bool camera, bool stream = false) {
  LinkOptions o;
  o.client.device = dev;
  o.client.camera = camera;
  o.client.stream_rate_hz = stream ? 20 : 0;
  o.backoff_min = 100ms;
  return o;
}

// Runs control steps at `period` for `duration`, like the executable's loop. Returns how many
// steps started more than 15 ms late (the test process was not scheduled: a loaded machine).
template <class F>
unsigned run_steps(Link& link, Clock::duration period, Clock::duration duration, F&& each) {
  auto next = Clock::now();
  const auto end = next + duration;
  unsigned late_starts = 0;
  while (Clock::now() < end) {
    if (Clock::now() - next > 15ms) ++late_starts;
    next += period;
    each(link.step({100, 100}, next));
    std::this_thread::sleep_until(next);
  }
  return late_starts;
}

}  // namespace agent::link::testing
