// Link against the firmware core behind a pty: garbage is counted and survived, a hang-up
// reconnects with back-off, and shutdown stops the robot.
#include <gtest/gtest.h>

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
