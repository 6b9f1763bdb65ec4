// Link figures against the firmware core behind a pty (prints, asserts nothing): poll gaps
// while 40x40 RGB565 images stream (median, p99, max), images per second, poll round trip,
// and the cost of one resynchronisation. Usage:
//   agent_link_bench [seconds] [time_scale] [stream|poll] [latency_ms]
// stream (default): our firmware's streaming mode; poll: the request/reply path of stock
// firmware. latency_ms delays the robot's bytes one way (a Bluetooth link adds 10-40 ms).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "agent_host/link/link.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using namespace std::chrono_literals;

namespace {

double ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  const double scale = argc > 2 ? std::atof(argv[2]) : 1.0;
  const bool stream = !(argc > 3 && std::string(argv[3]) == "poll");
  const int latency = argc > 4 ? std::atoi(argv[4]) : 0;
  testing::PtyRobot robot(scale, std::chrono::milliseconds(latency));
  LinkOptions o;
  o.client.stream_rate_hz = stream ? 20 : 0;
  o.client.device = robot.device();
  o.client.time_scale = scale;
  o.max_prox_gap = std::chrono::duration_cast<Clock::duration>(90ms / scale);
  o.stale_after = std::chrono::duration_cast<Clock::duration>(100ms / scale);
  o.margin = std::chrono::duration_cast<Clock::duration>(std::max(1ms, std::chrono::duration_cast<std::chrono::milliseconds>(5ms / scale)));
  Link link(o);
  if (!link.start()) {
    std::fprintf(stderr, "cannot start: %s\n", link.last_error().c_str());
    return 1;
  }
  const auto period = std::chrono::duration_cast<Clock::duration>(100ms / scale);
  std::vector<double> gaps, rtts, ages;
  std::optional<Clock::time_point> last;
  unsigned images = 0, steps = 0;
  auto next = Clock::now();
  const auto end = next + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    next += period;
    const auto t0 = Clock::now();
    StepResult r = link.poll_step({100, 100});
    if (r.sample) {
      rtts.push_back(ms(r.sample->time - t0));
      ages.push_back(ms(t0 - r.sample->time) * scale + (stream ? 0.0 : ms(r.sample->time - t0) * scale));
      if (last) gaps.push_back(ms(r.sample->time - *last));
    }
    link.fill_step({100, 100}, next, true, r);
    last = link.client().last_sample() ? std::optional<Clock::time_point>(link.client().last_sample()->time) : last;
    images += r.image ? 1 : 0;
    ++steps;
    std::this_thread::sleep_until(next);
  }
  std::printf("%s, time scale %.1f, latency %d ms, %u steps of %.1f ms wall, %u strips of an image\n",
              link.streaming() ? "streaming" : "polling", scale, latency, steps, ms(period), link.client().strips_per_image());
  const auto& c = link.counters();
  std::printf("images: %u used by the steps, %llu received (%.2f per mission second, wire allows %.2f)\n", images,
              static_cast<unsigned long long>(c.images), c.images / (seconds * scale), 11520.0 / 3203.0);
  std::printf("sensor samples %llu (%.1f per mission second), bad packets %llu\n",
              static_cast<unsigned long long>(c.polls), c.polls / (seconds * scale),
              static_cast<unsigned long long>(c.bad_packets));
  std::printf("proximity age when a step uses it, mission ms: median %.1f p99 %.1f\n", pct(ages, 0.5), pct(ages, 0.99));
  if (!link.streaming()) std::printf("poll round trip ms: median %.2f p99 %.2f\n", pct(rtts, 0.5), pct(rtts, 0.99));
  std::printf("step-to-step proximity gap ms (wall): median %.1f p99 %.1f; largest gap between samples %.1f; late %llu, fixture stalls %u\n",
              pct(gaps, 0.5), pct(gaps, 0.99), ms(link.worst_prox_gap()),
              static_cast<unsigned long long>(link.late_polls()), robot.stalls());
  // One resynchronisation: noise in front of a poll.
  robot.inject_to_host({0x13, 0x37, 0x00});
  std::this_thread::sleep_for(20ms);
  const auto t0 = Clock::now();
  StepResult r = link.poll_step({0, 0});
  const auto t1 = Clock::now();
  std::printf("poll after injected noise: %s in %.1f ms (garbage events %llu)\n", r.sample ? "ok" : "failed", ms(t1 - t0),
              static_cast<unsigned long long>(link.counters().garbage));
  link.shutdown();
  return 0;
}
