// PtyRobot: the firmware host port fed from a pty master at the UART's byte rate, with the
// firmware clock advanced in real time (10 ticks of 100 us per millisecond).
#include "pty_robot.hpp"

#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <stdexcept>

namespace agent::link::testing {

using Clock = std::chrono::steady_clock;

PtyRobot::PtyRobot(double time_scale, std::chrono::milliseconds latency) : scale_(time_scale), latency_(latency) {
  host_ = epuck_host_new();
  if (!host_) throw std::runtime_error("epuck_host_new failed");
  epuck_host_power_on(host_);
  char tmpl[] = "/tmp/agent_link_pty_XXXXXX";
  if (!mkdtemp(tmpl)) throw std::runtime_error("mkdtemp failed");
  dir_ = tmpl;
  link_ = dir_ + "/epuck";
  open_pty();
  thread_ = std::thread([this] { run(); });
}

PtyRobot::~PtyRobot() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (master_ >= 0) ::close(master_);
  ::unlink(link_.c_str());
  ::rmdir(dir_.c_str());
  epuck_host_free(host_);
}

void PtyRobot::open_pty() {
  termios raw{};
  cfmakeraw(&raw);
  int m = -1, s = -1;
  char name[128];
  if (openpty(&m, &s, name, &raw, nullptr) != 0) throw std::runtime_error("openpty failed");
  ::close(s);  // the client opens the slave by name
  ::fcntl(m, F_SETFL, ::fcntl(m, F_GETFL) | O_NONBLOCK);
  const std::string tmp = link_ + ".new";
  ::unlink(tmp.c_str());
  if (::symlink(name, tmp.c_str()) != 0 || ::rename(tmp.c_str(), link_.c_str()) != 0)
    throw std::runtime_error("cannot link the pty");
  master_ = m;
}

void PtyRobot::inject_to_host(const std::vector<uint8_t>& garbage) {
  std::lock_guard<std::mutex> lock(mu_);
  inject_.insert(inject_.end(), garbage.begin(), garbage.end());
}

void PtyRobot::hang_up() {
  std::lock_guard<std::mutex> lock(mu_);
  if (master_ >= 0) ::close(master_);
  master_ = -1;
}

void PtyRobot::reconnect() {
  std::lock_guard<std::mutex> lock(mu_);
  if (master_ >= 0) ::close(master_);
  master_ = -1;
  open_pty();
}

void PtyRobot::set_faults(double corrupt_rate, double drop_rate, bool to_robot, bool to_host) {
  std::lock_guard<std::mutex> lock(mu_);
  corrupt_rate_ = corrupt_rate;
  drop_rate_ = drop_rate;
  faults_to_robot_ = to_robot;
  faults_to_host_ = to_host;
}

void PtyRobot::rewrite_to_robot(const std::string& from, const std::string& to, unsigned times) {
  if (from.size() != to.size() || from.empty()) throw std::invalid_argument("rewrite_to_robot: same length, not empty");
  std::lock_guard<std::mutex> lock(mu_);
  rewrite_from_ = from;
  rewrite_to_ = to;
  rewrite_times_ = times;
}

void PtyRobot::set_radio(double bytes_per_s, double buffer_bytes) {
  std::lock_guard<std::mutex> lock(mu_);
  radio_bps_ = bytes_per_s;
  radio_buffer_ = buffer_bytes;
}

void PtyRobot::set_latency(std::chrono::milliseconds latency) {
  std::lock_guard<std::mutex> lock(mu_);
  latency_ = latency;
}

void PtyRobot::apply_faults(std::vector<uint8_t>& bytes, std::size_t from, bool to_robot) {
  if ((to_robot ? !faults_to_robot_ : !faults_to_host_) || (corrupt_rate_ <= 0 && drop_rate_ <= 0)) return;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::size_t out = from;
  for (std::size_t i = from; i < bytes.size(); ++i) {
    if (drop_rate_ > 0 && u(rng_) < drop_rate_) {
      ++dropped_;
      continue;
    }
    uint8_t b = bytes[i];
    if (corrupt_rate_ > 0 && u(rng_) < corrupt_rate_) {
      b = static_cast<uint8_t>(b ^ (1u << (rng_() % 8)));
      ++corrupted_;
    }
    bytes[out++] = b;
  }
  bytes.resize(out);
}

std::vector<uint8_t> PtyRobot::take_received() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<uint8_t> out;
  out.swap(received_);
  return out;
}

void PtyRobot::run() {
  // Byte budgets at 115200 baud, 8N1: 11520 bytes/s each way.
  constexpr double kBytesPerSecond = 11520.0;
  auto last = Clock::now();
  double in_budget = 0, out_budget = 0;
  double tick_debt = 0;
  std::vector<uint8_t> pending_in;  // read from the master, not yet clocked into the UART
  uint8_t buf[512];
  while (!stop_) {
    std::this_thread::sleep_for(std::chrono::microseconds(500));
    std::lock_guard<std::mutex> lock(mu_);
    const auto now = Clock::now();
    if (now - last > std::chrono::milliseconds(15)) ++stalls_;
    const double dt = std::chrono::duration<double>(now - last).count() * scale_;  // robot time
    last = now;
    // A UART does not bank idle time: the budget holds at most what one loop turn moves (a
    // short reply still takes its 87 us per byte), so a stalled thread cannot burst later.
    const double cap = std::max(8.0, dt * kBytesPerSecond);
    in_budget = std::min(in_budget + dt * kBytesPerSecond, cap);
    out_budget = std::min(out_budget + dt * kBytesPerSecond, cap);
    if (master_ >= 0) {
      const ssize_t r = ::read(master_, buf, sizeof buf);
      if (r > 0) {
        const std::size_t from = pending_in.size();
        pending_in.insert(pending_in.end(), buf, buf + r);
        apply_faults(pending_in, from, true);
        for (auto it = pending_in.begin(); rewrite_times_ > 0;) {
          it = std::search(it, pending_in.end(), rewrite_from_.begin(), rewrite_from_.end(),
                           [](uint8_t a, char b) { return a == static_cast<uint8_t>(b); });  // (bytes >= 0x80 too)
          if (it == pending_in.end()) break;
          std::copy(rewrite_to_.begin(), rewrite_to_.end(), it);
          --rewrite_times_;
        }
      }
    }
    std::size_t n_in = std::min<std::size_t>(pending_in.size(), static_cast<std::size_t>(in_budget));
    if (n_in > 0) {
      // Bytes beyond the 64-byte ring are dropped by the firmware (counted), as on the robot.
      epuck_host_uart_in(host_, pending_in.data(), n_in);
      received_.insert(received_.end(), pending_in.begin(), pending_in.begin() + n_in);
      pending_in.erase(pending_in.begin(), pending_in.begin() + n_in);
      in_budget -= static_cast<double>(n_in);
    }
    // After a stall (loaded CI machine) the firmware clock does not catch up in one burst:
    // a request parsed early in a long burst would see stale counters, which no real robot does.
    tick_debt = std::min(tick_debt + dt * 10000.0, 20.0 * scale_);
    const auto ticks = static_cast<uint32_t>(tick_debt);
    if (ticks > 0) {
      epuck_host_run(host_, ticks);
      tick_debt -= ticks;
    }
    if (epuck_host_reset_requested(host_)) epuck_host_power_on(host_);
    auto room = std::min<std::size_t>(static_cast<std::size_t>(out_budget), sizeof buf);
    const double radio_rate = radio_bps_ * scale_;  // bytes per wall second
    if (radio_rate > 0) {  // the UART waits while the radio's buffer is full
      const double backlog = std::max(0.0, std::chrono::duration<double>(radio_free_ - now).count() * radio_rate);
      radio_peak_ = std::max(radio_peak_, backlog);
      room = std::min<std::size_t>(room, static_cast<std::size_t>(std::max(0.0, radio_buffer_ - backlog)));
    }
    std::size_t n_out = 0;
    if (!inject_.empty()) {
      n_out = std::min(room, inject_.size());
      std::copy(inject_.begin(), inject_.begin() + static_cast<long>(n_out), buf);
      inject_.erase(inject_.begin(), inject_.begin() + static_cast<long>(n_out));
    } else {
      n_out = epuck_host_uart_out(host_, buf, room);
    }
    out_budget -= static_cast<double>(n_out);
    if (n_out > 0 && faults_to_host_ && (corrupt_rate_ > 0 || drop_rate_ > 0)) {
      std::vector<uint8_t> hit(buf, buf + n_out);
      apply_faults(hit, 0, false);
      std::copy(hit.begin(), hit.end(), buf);
      n_out = hit.size();
    }
    for (std::size_t i = 0; i < n_out; ++i) {
      auto at = now;
      if (radio_rate > 0) {
        radio_free_ = std::max(radio_free_, now) +
                      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / radio_rate));
        at = radio_free_;
      }
      delayed_.emplace_back(at + latency_, buf[i]);
    }
    std::size_t due = 0;
    while (due < delayed_.size() && due < sizeof buf && delayed_[due].first <= now) buf[due] = delayed_[due].second, ++due;
    if (due > 0) {
      delayed_.erase(delayed_.begin(), delayed_.begin() + static_cast<long>(due));
      if (master_ >= 0) {
        const ssize_t w = ::write(master_, buf, due);
        (void)w;  // a full pty buffer drops bytes, like a radio link would
      }
    }
  }
}

}  // namespace agent::link::testing
