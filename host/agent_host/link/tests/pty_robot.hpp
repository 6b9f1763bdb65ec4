// Test fixture: one e-puck firmware core (host port) behind a real pty, run in a thread and
// paced at 115200 baud both ways, reachable through a stable symlink so a hang-up and
// reconnect can be staged (close the master, open a new pty, re-point the link).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

extern "C" {
#include "epuck_host.h"
}

namespace agent::link::testing {

class PtyRobot {
 public:
  // time_scale: firmware time and the UART run this many times faster than the wall clock,
  // as the HIL stub does in a time-scaled mission.
  // latency: extra one-way delay of robot -> host bytes (a Bluetooth link adds 10-40 ms).
  explicit PtyRobot(double time_scale = 1.0, std::chrono::milliseconds latency = std::chrono::milliseconds(0));
  ~PtyRobot();
  PtyRobot(const PtyRobot&) = delete;
  PtyRobot& operator=(const PtyRobot&) = delete;

  // Path the client opens (a symlink to the current pty slave).
  const std::string& device() const { return link_; }

  // Runs `fn` on the robot with the robot thread paused (the firmware state is not thread-safe).
  template <class F>
  auto with(F&& fn) {
    std::lock_guard<std::mutex> lock(mu_);
    return fn(host_);
  }
  int16_t motor_speed(int side) { return with([&](epuck_host* h) { return epuck_host_motor_speed(h, side); }); }
  int64_t motor_steps(int side) { return with([&](epuck_host* h) { return epuck_host_motor_steps(h, side); }); }

  // Bytes inserted into the robot -> host stream at the next opportunity (line noise).
  void inject_to_host(const std::vector<uint8_t>& garbage);
  // Closes the pty master (the client sees a hang-up); the robot keeps running.
  void hang_up();
  // Opens a new pty and re-points device() at it.
  void reconnect();
  // Link faults, as the HIL stub's [faults]: per byte, one random bit flipped with
  // corrupt_rate, the byte lost with drop_rate; on host -> robot bytes (to_robot) and/or
  // robot -> host bytes (to_host). Rates 0 clear them. Seeded: the same bytes are hit the same way.
  void set_faults(double corrupt_rate, double drop_rate, bool to_robot = true, bool to_host = false);
  // The next `times` occurrences of `from` in host -> robot bytes arrive as `to` (same length):
  // a corrupted byte at a chosen place, e.g. a digit of a J line.
  void rewrite_to_robot(const std::string& from, const std::string& to, unsigned times);
  unsigned rewrites_left() { return with([&](epuck_host*) { return rewrite_times_; }); }
  // A radio between the robot's UART and the host, robot -> host (the HIL's bluetooth profile,
  // sim/hil_stub/hil_stub/robot/profiles.py): it carries `bytes_per_s` of robot time, and the
  // UART waits while `buffer_bytes` are queued in it. 0: none (the bare wire).
  void set_radio(double bytes_per_s, double buffer_bytes = 1024);
  // Most bytes queued in the radio since the last reset_radio_peak() (what a sensor packet
  // waited behind).
  double radio_peak() { return with([&](epuck_host*) { return radio_peak_; }); }
  void reset_radio_peak() { with([&](epuck_host*) { radio_peak_ = 0; return 0; }); }
  // Changes the robot -> host latency given at construction (bytes already sent keep theirs).
  void set_latency(std::chrono::milliseconds latency);
  // Bytes hit so far (corrupted, dropped), both directions.
  uint64_t corrupted() { return with([&](epuck_host*) { return corrupted_; }); }
  uint64_t dropped() { return with([&](epuck_host*) { return dropped_; }); }
  // The firmware clock in seconds: mission time of a 1x run (robot time of a scaled one).
  double robot_seconds() { return with([](epuck_host* h) { return epuck_host_time_ticks(h) * 1e-4; }); }
  // Bytes the host sent since the last call (for checking what the client wrote).
  std::vector<uint8_t> take_received();
  // Times the robot thread was not scheduled for more than 15 ms (a loaded machine): timing
  // assertions forgive that many misses, since no link schedule can beat a stalled process.
  unsigned stalls() const { return stalls_.load(); }

 private:
  void open_pty();
  void run();
  void apply_faults(std::vector<uint8_t>& bytes, std::size_t from, bool to_robot);  // under mu_

  const double scale_;
  std::chrono::milliseconds latency_;  // guarded by mu_
  std::vector<std::pair<std::chrono::steady_clock::time_point, uint8_t>> delayed_;  // robot thread only
  epuck_host* host_ = nullptr;
  std::mutex mu_;
  int master_ = -1;  // guarded by mu_
  std::string dir_, link_;
  std::vector<uint8_t> inject_, received_;
  double radio_bps_ = 0, radio_buffer_ = 1024, radio_peak_ = 0;  // guarded by mu_
  std::chrono::steady_clock::time_point radio_free_{};  // robot thread: the radio's last byte leaves then
  double corrupt_rate_ = 0, drop_rate_ = 0;  // guarded by mu_, as the fault counts
  bool faults_to_robot_ = true, faults_to_host_ = false;
  uint64_t corrupted_ = 0, dropped_ = 0;
  std::string rewrite_from_, rewrite_to_;
  unsigned rewrite_times_ = 0;
  std::mt19937_64 rng_{20261217};
  std::atomic<bool> stop_{false};
  std::atomic<unsigned> stalls_{0};
  std::thread thread_;
};

}  // namespace agent::link::testing
