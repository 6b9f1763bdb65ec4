// EpuckClient against the real firmware core behind a pty: identification, the poll batch
// (proximity, step counters, speeds), 16-bit counter unwrapping and clear connect failures.
#include <gtest/gtest.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <string>
#include <thread>

#include "agent_host/link/epuck_client.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using agent::link::testing::PtyRobot;
using namespace std::chrono_literals;

namespace {

// The polling path (what stock firmware gets), exercised against our firmware's core.
ClientOptions opts(const std::string& dev, bool camera = false) {
  ClientOptions o;
  o.device = dev;
  o.camera = camera;
  o.stream_rate_hz = 0;
  return o;
}

void send_ascii(PtyRobot& r, const std::string& line) {
  r.with([&](epuck_host* h) {
    epuck_host_uart_in(h, reinterpret_cast<const uint8_t*>(line.data()), line.size());
    epuck_host_run(h, 200);
    uint8_t sink[256];
    while (epuck_host_uart_out(h, sink, sizeof sink) > 0) {}
    return 0;
  });
}

}  // namespace

TEST(HilClient, IdentifiesOurFirmwareAndArmsItsWatchdog) {
  PtyRobot robot;
  EpuckClient c(opts(robot.device()));
  ASSERT_TRUE(c.connect()) << c.last_error();
  EXPECT_EQ(c.firmware().kind, mas::serial::FirmwareKind::Ours);
  EXPECT_NE(c.firmware().version.find("epuck-mas"), std::string::npos);
  EXPECT_EQ(c.firmware().hw.value_or(0), 0xFFFF);
  const auto sent = robot.take_received();
  const std::string text(sent.begin(), sent.end());
  EXPECT_NE(text.find("V\r"), std::string::npos);
  EXPECT_NE(text.find("#W,500\r"), std::string::npos);
}

TEST(HilClient, OnePollBatchReadsProximityAndStepsAndSetsTheSpeeds) {
  PtyRobot robot;
  robot.with([](epuck_host* h) {
    epuck_host_set_ir(h, 2, 1000, 700);  // raw proximity = ambient - lit = 700
    epuck_host_set_ir(h, 7, 3000, 40);
    return 0;
  });
  EpuckClient c(opts(robot.device()));
  ASSERT_TRUE(c.connect()) << c.last_error();
  auto s0 = c.poll({300, -200});
  ASSERT_TRUE(s0) << c.last_error();
  EXPECT_EQ(s0->prox[2], 700);
  EXPECT_EQ(s0->prox[7], 40);
  EXPECT_EQ(s0->prox[0], 0);
  EXPECT_EQ(robot.motor_speed(0), 300);
  EXPECT_EQ(robot.motor_speed(1), -200);
  const int64_t fw0 = robot.motor_steps(0);
  std::this_thread::sleep_for(500ms);
  auto s1 = c.poll({1500, -1500});  // clamped by the client to the firmware's limit
  ASSERT_TRUE(s1) << c.last_error();
  const int64_t fw1 = robot.motor_steps(0);
  EXPECT_NEAR(static_cast<double>(s1->steps_left - s0->steps_left), static_cast<double>(fw1 - fw0), 15.0);
  EXPECT_NEAR(static_cast<double>(s1->steps_left - s0->steps_left), 150.0, 30.0);
  EXPECT_LT(s1->steps_right - s0->steps_right, -70);
  EXPECT_EQ(robot.motor_speed(0), 1000);
  EXPECT_EQ(robot.motor_speed(1), -1000);
  EXPECT_EQ(c.counters().polls, 2u);
  // A stalled machine can split the boot banner around the start-up drain (counted as garbage
  // then); on a quiet one nothing is counted.
  EXPECT_LE(c.counters().errors(), robot.stalls());
}

TEST(HilClient, UnwrapsTheSixteenBitCountersOfTheFirmware) {
  PtyRobot robot;
  send_ascii(robot, "P,32600,-32600\r");  // counters close to the wrap
  EpuckClient c(opts(robot.device()));
  ASSERT_TRUE(c.connect()) << c.last_error();
  auto s0 = c.poll({1000, -1000});
  ASSERT_TRUE(s0);
  // Polls every 100 ms until 400 steps each way are counted: from 32600 that is past +32767 on
  // the left and past -32768 on the right (about 0.4 s of robot time; a loaded machine runs the robot slower:
  // up to 5 s of wall time), each count going on from the one before.
  auto last = s0;
  const auto end = Clock::now() + 5s;
  while (Clock::now() < end && last->steps_left - s0->steps_left <= 400) {
    std::this_thread::sleep_for(100ms);
    auto s = c.poll({1000, -1000});
    ASSERT_TRUE(s) << c.last_error();
    EXPECT_GE(s->steps_left, last->steps_left);
    EXPECT_LE(s->steps_right, last->steps_right);
    last = s;
  }
  auto s1 = c.poll({0, 0});
  ASSERT_TRUE(s1);
  EXPECT_GT(s1->steps_left - s0->steps_left, 400);
  EXPECT_LT(s1->steps_right - s0->steps_right, -400);
  EXPECT_EQ(c.counters().garbage, 0u);
}

TEST(HilClient, ConnectFailsClearlyWhenNothingAnswersOrTheDeviceIsMissing) {
  termios raw{};
  cfmakeraw(&raw);
  int m = -1, s = -1;
  char name[128];
  ASSERT_EQ(openpty(&m, &s, name, &raw, nullptr), 0);
  ClientOptions o = opts(name);
  o.line_timeout = 200ms;
  EpuckClient silent(o);
  EXPECT_FALSE(silent.connect());
  EXPECT_NE(silent.last_error().find("no reply to V"), std::string::npos) << silent.last_error();
  ::close(s);
  ::close(m);
  EpuckClient missing(opts("/dev/rfcomm-not-there"));
  EXPECT_FALSE(missing.connect());
  EXPECT_NE(missing.last_error().find("/dev/rfcomm-not-there"), std::string::npos);
}
