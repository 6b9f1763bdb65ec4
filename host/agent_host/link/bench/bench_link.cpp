// Link figures against the firmware core behind a pty (prints, asserts nothing): poll gaps
// while 40x40 RGB565 images stream (median, p99, max), images per second, poll round trip,
// and the cost of one resynchronisation. Usage: agent_link_bench [seconds] [time_scale]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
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
  testing::PtyRobot robot(scale);
  LinkOptions o;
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
  std::vector<double> gaps, rtts;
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
      if (last) gaps.push_back(ms(r.sample->time - *last));
    }
    link.fill_step({100, 100}, next, true, r);
    last = link.client().last_sample() ? std::optional<Clock::time_point>(link.client().last_sample()->time) : last;
    images += r.image ? 1 : 0;
    ++steps;
    std::this_thread::sleep_until(next);
  }
  std::printf("time scale %.1f, %u steps of %.1f ms wall, %u strips of an image\n", scale, steps, ms(period),
              link.client().strips_per_image());
  std::printf("images: %u (%.2f per mission second)\n", images, images / (seconds * scale));
  std::printf("poll round trip ms: median %.2f p99 %.2f\n", pct(rtts, 0.5), pct(rtts, 0.99));
  std::printf("step-to-step proximity gap ms (wall): median %.1f p99 %.1f max %.1f; late polls %llu, fixture stalls %u\n",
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
