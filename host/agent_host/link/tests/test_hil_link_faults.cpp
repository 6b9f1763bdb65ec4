// Link against the firmware core behind a pty: garbage is counted and survived, the motors stop
// on stale proximity while the line drains, a hang-up reconnects with back-off, and shutdown
// stops the robot.
#include <gtest/gtest.h>

#include <atomic>
#include <iostream>
#include <thread>

#include "hil_steps.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using namespace agent::link::testing;

TEST(HilLink, GarbageIsCountedAndTheLinkCarriesOn) {
  PtyRobot robot;
  Link link(opts(robot.device(), false));
  ASSERT_TRUE(link.start()) << link.last_error();
  unsigned good = 0;
  run_steps(link, 50ms, 1500ms, [&](const StepResult& r) {
    good += r.sample ? 1 : 0;
    if (good == 5) robot.inject_to_host({0x13, 0x37, 0xfe, 0x00, 0x7f, 0x0d, 0x51});
  });
  EXPECT_GE(link.counters().garbage, 1u);
  EXPECT_GE(good, 20u);
  EXPECT_EQ(link.state(), LinkState::Up);
  EXPECT_EQ(robot.motor_speed(0), 100);
}

// Noise from the robot makes the client drain the line (until it is quiet for 60 ms, up to 2 s),
// and the resynchronisation's own zero speeds are lost (a corrupted -'D'). A drain is a wait
// like any other: once the proximity is older than its bound the stop goes out, and again every
// resend period, so the motors stop within the bound and one resend, not when the firmware's
// watchdog (500 ms) runs out.
TEST(HilLink, MotorsStopOnStaleProximityWhileTheLineDrains) {
  PtyRobot robot;
  const LinkOptions o = opts(robot.device(), false);
  Link link(o);
  ASSERT_TRUE(link.start()) << link.last_error();
  ASSERT_TRUE(link.step({300, 300}, Clock::now() + 100ms).sample);
  ASSERT_EQ(robot.motor_speed(0), 300);
  const Clock::time_point sampled = link.client().last_sample()->time;
  const uint64_t resyncs = link.counters().resyncs;
  // The resync's -'s' 0 0, 0x00, -'D' 0 0 arrives with the -'D' as a zero byte.
  robot.rewrite_to_robot(std::string("\x8d\x00\x00\x00\xbc", 5), std::string(5, '\0'), 1);
  std::atomic<bool> noisy{true}, watching{true};
  std::atomic<int64_t> stopped_ns{0};
  std::thread noise([&] {
    const auto end = Clock::now() + 400ms;
    while (noisy && Clock::now() < end) {
      robot.inject_to_host({0x13, 0x37, 0xfe, 0x7f, 0x51});
      std::this_thread::sleep_for(10ms);
    }
  });
  std::thread watch([&] {
    while (watching && stopped_ns == 0) {
      if (robot.motor_speed(0) == 0 && robot.motor_speed(1) == 0)
        stopped_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - sampled).count();
      std::this_thread::sleep_for(1ms);
    }
  });
  run_steps(link, 100ms, 1200ms, [](const StepResult&) {});
  noisy = false;
  watching = false;
  noise.join();
  watch.join();
  EXPECT_GT(link.counters().resyncs, resyncs);
  EXPECT_EQ(robot.rewrites_left(), 0u) << "the resync's stop was not sent";
  ASSERT_NE(stopped_ns.load(), 0) << "the motors never stopped";
  const double stopped_ms = stopped_ns.load() * 1e-6;
  const double bound_ms = std::chrono::duration<double, std::milli>(o.max_prox_gap).count();
  std::cout << "  motors stopped " << stopped_ms << " ms after the last sample (bound " << bound_ms
            << " ms, stalls " << robot.stalls() << ", stale stops " << link.counters().stale_stops
            << ", resends " << link.counters().stop_resends << ", resyncs " << link.counters().resyncs - resyncs
            << ", garbage " << link.counters().garbage << ")\n";
  // One resend period (a third of the bound) and the bytes' few ms on top; a stalled robot
  // thread may add a stall, still far short of the watchdog.
  EXPECT_LE(stopped_ms, robot.stalls() ? 400.0 : bound_ms * 4 / 3 + 20.0);
}

TEST(HilLink, HangUpThenReconnectWithBackoff) {
  PtyRobot robot;
  Link link(opts(robot.device(), false));
  ASSERT_TRUE(link.start()) << link.last_error();
  bool hung = false, saw_reconnecting = false;
  unsigned after = 0;
  std::thread replug;
  run_steps(link, 50ms, 3s, [&](const StepResult& r) {
    if (link.counters().polls == 5 && !hung) {
      hung = true;
      robot.hang_up();
    }
    if (r.state == LinkState::Reconnecting && !saw_reconnecting) {
      saw_reconnecting = true;  // the radio comes back 400 ms later
      replug = std::thread([&robot] { std::this_thread::sleep_for(400ms); robot.reconnect(); });
    }
    if (saw_reconnecting && r.sample) ++after;
  });
  if (replug.joinable()) replug.join();
  EXPECT_TRUE(saw_reconnecting);
  EXPECT_GE(link.counters().hangups, 1u);
  EXPECT_EQ(link.counters().reconnects, 1u);
  EXPECT_GE(after, 5u);
  EXPECT_EQ(link.state(), LinkState::Up) << link.last_error();
}

TEST(HilLink, ShutdownStopsTheRobot) {
  PtyRobot robot;
  Link link(opts(robot.device(), false));
  ASSERT_TRUE(link.start()) << link.last_error();
  ASSERT_TRUE(link.step({500, 400}, Clock::now() + 100ms).sample);
  EXPECT_EQ(robot.motor_speed(0), 500);
  EXPECT_EQ(robot.motor_speed(1), 400);
  EXPECT_TRUE(link.shutdown()) << link.last_error();
  EXPECT_EQ(robot.motor_speed(0), 0);
  EXPECT_EQ(robot.motor_speed(1), 0);
  EXPECT_EQ(link.state(), LinkState::Down);
}
