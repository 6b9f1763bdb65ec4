// Benchmark: planner step on 120x240 and 1000x1000 maps (median and p99 microseconds, one
// core) for each kernel, the charge-plane rebuild, the full hybrid controller step and the
// camera target detection.
// Usage: agent_control_bench [--quick]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <vector>
#if defined(__linux__)
#include <sched.h>
#endif

#include "agent_host/control/hybrid_controller.hpp"

using namespace agent_host::control;
using Clock = std::chrono::steady_clock;

namespace {

struct Stats {
  double median, p99;
};

Stats measure(int reps, const std::function<void(int)>& fn) {
  for (int k = 0; k < std::max(3, reps / 20); ++k) fn(k);  // warm caches and branch predictors
  std::vector<double> us(static_cast<std::size_t>(reps));
  for (int k = 0; k < reps; ++k) {
    const auto t0 = Clock::now();
    fn(k);
    us[static_cast<std::size_t>(k)] = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  }
  std::sort(us.begin(), us.end());
  return {us[us.size() / 2], us[std::min(us.size() - 1, us.size() * 99 / 100)]};
}

// A map part-way through a run: explored (free) near the start, unknown further away, some
// objects, visit counts around the coverage count.
struct BenchMap {
  std::vector<std::uint8_t> occ, vis;
  MapView view;
  BenchMap(int rows, int cols, std::mt19937& rng) : occ(std::size_t(rows) * cols), vis(occ.size()) {
    std::uniform_int_distribution<int> level(0, 254), v(0, 3);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) {
        const std::size_t k = std::size_t(i) * cols + j;
        occ[k] = static_cast<std::uint8_t>(j < cols / 3 ? 0 : (rng() % 20 == 0 ? level(rng) : 127));
        vis[k] = static_cast<std::uint8_t>(v(rng));
      }
    view.rows = rows;
    view.cols = cols;
    view.occupancy = occ.data();
    view.visits = vis.data();
    view.coverage_count = 1;
  }
};

volatile double g_sink;  // keeps results alive

void bench_planner(int rows, int cols, int reps, std::mt19937& rng) {
  BenchMap m(rows, cols, rng);
  std::uniform_real_distribution<double> ux(0, rows), uz(0, cols);
  std::vector<Pose2> poses(64);
  for (auto& p : poses) p = {ux(rng), uz(rng), 0.0};
  const std::vector<Peer> peers{{1, {ux(rng), uz(rng), 0}, 100}, {2, {ux(rng), uz(rng), 0}, 100},
                                {3, {ux(rng), uz(rng), 0}, 100}, {4, {ux(rng), uz(rng), 0}, 100},
                                {5, {ux(rng), uz(rng), 0}, 100}};
  PotentialPlanner pl;
  pl.set_map(m.view);
  std::printf("map %dx%d (%d cells)\n", rows, cols, rows * cols);
  for (PlannerKernel k : {PlannerKernel::kAvx2, PlannerKernel::kPortable}) {
    if (k == PlannerKernel::kAvx2 && !avx2_kernel_available()) continue;
    pl.set_kernel(k);
    const Stats s = measure(reps, [&](int i) { g_sink = pl.plan(poses[i % 64], peers).heading; });
    std::printf("  plan (cached charges), %-8s kernel: median %9.1f us  p99 %9.1f us\n",
                k == PlannerKernel::kAvx2 ? "avx2" : "portable", s.median, s.p99);
  }
  pl.set_kernel(PlannerKernel::kAuto);
  const Stats sm = measure(reps, [&](int) { pl.set_map(m.view); g_sink = pl.has_map(); });
  std::printf("  set_map (charge plane from uint8 planes):  median %9.1f us  p99 %9.1f us\n", sm.median, sm.p99);
  const Stats sf = measure(reps, [&](int i) {
    pl.set_map(m.view);
    g_sink = pl.plan(poses[i % 64], peers).heading;
  });
  std::printf("  full step (set_map + plan):                median %9.1f us  p99 %9.1f us\n", sf.median, sf.p99);
}

void bench_controller(int reps, std::mt19937& rng) {
  BenchMap m(120, 240, rng);
  std::vector<TargetDetection> det(1);
  det[0].centre_range_cm = 60;
  for (bool new_map : {false, true}) {
    HybridController c;
    ControllerInputs in;
    in.pose = {60, 120, 0.3};
    in.peers = {{1, {30, 50, 0}, 100}, {2, {90, 200, 0}, 100}};
    in.map = &m.view;
    c.step(in);
    in.map = new_map ? &m.view : nullptr;
    const Stats s = measure(reps, [&](int i) {
      in.ir[0] = (i % 10 == 0) ? 400 : 50;  // avoidance one step in ten
      in.detections = (i % 4 == 0) ? &det : nullptr;
      in.pose.x = 20 + (i % 80);
      g_sink = c.step(in).heading_cmd;
    });
    std::printf("controller step 120x240, %-22s median %9.1f us  p99 %9.1f us\n",
                new_map ? "with a new map:" : "map kept from before:", s.median, s.p99);
  }
}

void bench_detector(int reps) {
  cv::Mat img(40, 40, CV_8UC3, cv::Scalar(150, 150, 150));
  img(cv::Rect(13, 8, 14, 24)).setTo(cv::Scalar(12, 12, 12));  // one dark target
  const Stats s = measure(reps, [&](int) { g_sink = detect_targets(img).targets.size(); });
  std::printf("camera target detection, 40x40 RGB image:   median %9.1f us  p99 %9.1f us\n", s.median, s.p99);
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
#if defined(__linux__)
  cpu_set_t set;  // one core: stay on the CPU we started on
  CPU_ZERO(&set);
  CPU_SET(sched_getcpu(), &set);
  sched_setaffinity(0, sizeof(set), &set);
#endif
  std::printf("agent_control planner benchmark (AVX2+FMA kernel %s on this CPU)\n",
              avx2_kernel_available() ? "available" : "not available");
  std::mt19937 rng(2011);
  bench_planner(120, 240, quick ? 500 : 5000, rng);
  bench_planner(1000, 1000, quick ? 20 : 200, rng);
  bench_controller(quick ? 500 : 5000, rng);
  bench_detector(quick ? 200 : 2000);
  return 0;
}
