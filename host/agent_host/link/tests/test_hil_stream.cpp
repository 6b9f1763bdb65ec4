// Streaming against the real firmware core behind a pty (protocol/serial.md 9): our firmware
// is detected and streams, frames arrive with no poll in the loop, a dead host's robot stops
// (the watchdog our host arms), a stock-style client keeps driving, a stale stream is stopped
// by the next host's resync, and the speeds' lease stops the robot at the proximity bound when
// every stop is lost.
#include <gtest/gtest.h>

#include <atomic>
#include <iostream>
#include <string>
#include <thread>

#include "agent_host/link/link.hpp"
#include "hil_steps.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using agent::link::testing::PtyRobot;
using agent::link::testing::opts;
using agent::link::testing::run_steps;

namespace {

unsigned stream_rate(PtyRobot& r) {
  return r.with([](epuck_host* h) { return epuck_host_stream_rate(h); });
}

}  // namespace

TEST(HilStream, OurFirmwareStreamsSensorsAndFramesWithoutPolls) {
  PtyRobot robot;
  Link link(opts(robot.device(), true, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  EXPECT_TRUE(link.streaming());
  EXPECT_TRUE(link.firmware().has_streaming());
  EXPECT_EQ(stream_rate(robot), 20u);
  EXPECT_EQ(link.client().stream_info().frame_bytes, 3203);
  EXPECT_EQ(link.client().stream_info().orientation, 0);
  robot.take_received();
  unsigned samples = 0, images = 0, steps = 0;
  const unsigned late = run_steps(link, 100ms, 4s, [&](const StepResult& r) {
    ++steps;
    samples += r.sample ? 1 : 0;
    images += r.image ? 1 : 0;
    if (r.image) EXPECT_EQ(r.image->pixels.size(), 3200u);
  });
  EXPECT_TRUE(link.camera_off_reason().empty()) << link.camera_off_reason();
  EXPECT_GE(samples + late, steps - 1);
  // 3.4 frames per second of wire; generous for a loaded machine
  EXPECT_GE(images + 2 * late + 2 * robot.stalls(), 8u) << "late " << late << " stalls " << robot.stalls();
  EXPECT_GE(link.counters().polls, 60u);  // sensor packets: 20 per second
  EXPECT_EQ(link.counters().bad_packets, 0u);
  // the host sent only speeds: no getter byte (-'N' 0xb2, -'Q' 0xaf, -'I' 0xb7)
  for (uint8_t b : robot.take_received()) EXPECT_TRUE(b != 0xb2 && b != 0xaf && b != 0xb7) << int(b);
  EXPECT_EQ(robot.motor_speed(0), 100);
  ASSERT_TRUE(link.shutdown()) << link.last_error();
  EXPECT_EQ(stream_rate(robot), 0u);
  EXPECT_EQ(robot.motor_speed(0), 0);
}

TEST(HilStream, OurHostsRobotStopsWhenTheHostDies) {
  PtyRobot robot;
  ClientOptions o = opts(robot.device(), false, true).client;
  o.watchdog_ms = 500;
  {
    EpuckClient c(o);
    ASSERT_TRUE(c.connect()) << c.last_error();
    EXPECT_EQ(robot.with([](epuck_host* h) { return epuck_host_watchdog_ms(h); }), 500);
    std::optional<Sample> s;
    std::optional<mas::serial::Image> img;
    ASSERT_TRUE(c.stream_io({300, 300}, Clock::now() + 100ms, &s, &img));
    EXPECT_TRUE(s.has_value());
    std::this_thread::sleep_for(100ms);
    EXPECT_EQ(robot.motor_speed(0), 300);
    c.close();  // the host dies: no stop, no further command
  }
  std::this_thread::sleep_for(1200ms);
  EXPECT_EQ(robot.motor_speed(0), 0);
  EXPECT_EQ(robot.with([](epuck_host* h) { return epuck_host_watchdog_trips(h); }), 1u);
}

TEST(HilStream, AStockStyleClientThatSetsASpeedOnceKeepsDriving) {
  PtyRobot robot;
  SerialPort port;
  ASSERT_TRUE(port.open(robot.device())) << port.last_error();
  port.drain(50ms, 2s);  // the banner
  const std::string d = "D,250,250\r";
  ASSERT_EQ(port.write_all(reinterpret_cast<const uint8_t*>(d.data()), d.size(), Clock::now() + 1s), Io::Ok);
  std::string line;
  ASSERT_EQ(port.read_line(line, Clock::now() + 1s), Io::Ok);
  EXPECT_EQ(line, "d");
  std::this_thread::sleep_for(3s);  // a stock robot has no watchdog: it keeps driving
  EXPECT_EQ(robot.motor_speed(0), 250);
  EXPECT_EQ(robot.with([](epuck_host* h) { return epuck_host_watchdog_trips(h); }), 0u);
}

TEST(HilStream, TheNextHostStopsAStaleStreamAndStreamsAgain) {
  PtyRobot robot;
  const ClientOptions o = opts(robot.device(), true, true).client;
  {
    EpuckClient first(o);
    ASSERT_TRUE(first.connect()) << first.last_error();
    first.close();  // died while the robot streams
  }
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(stream_rate(robot), 20u);
  EpuckClient second(o);
  ASSERT_TRUE(second.connect()) << second.last_error();
  EXPECT_TRUE(second.streaming());
  EXPECT_EQ(second.firmware().kind, mas::serial::FirmwareKind::Ours);
}

TEST(HilStream, StreamingOffPollsAsWithStockFirmware) {
  PtyRobot robot;
  Link link(opts(robot.device(), false, false));
  ASSERT_TRUE(link.start()) << link.last_error();
  EXPECT_FALSE(link.streaming());
  EXPECT_EQ(stream_rate(robot), 0u);
  const auto r = link.step({0, 0}, Clock::now() + 100ms);
  EXPECT_TRUE(r.sample.has_value());
}

// Sensor packets stop for longer than the proximity bound (here the radio's delay jumps by
// 150 ms), so the link stops the motors; when packets come again within the step, the step's
// speeds go out at once instead of with the next step (the robot stood for the rest of it).
TEST(HilStream, AfterAStaleStopTheStepsSpeedsResumeWithTheNextSensorPacket) {
  PtyRobot robot;
  Link link(opts(robot.device(), false, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  ASSERT_TRUE(link.streaming());
  run_steps(link, 300ms, 1s, [](const StepResult&) {});
  ASSERT_EQ(robot.motor_speed(0), 100);
  const auto before = link.client().counters();
  robot.set_latency(150ms);
  unsigned late = 0, stopped_and_driving = 0;
  auto next = Clock::now();
  for (int i = 0; i < 4; ++i) {
    if (Clock::now() - next > 15ms) ++late;
    next += 300ms;
    const uint64_t stops = link.client().counters().stale_stops;
    link.step({100, 100}, next);
    // A step in which the motors were stopped on stale proximity ends with them driving.
    if (link.client().counters().stale_stops > stops && robot.motor_speed(0) == 100) ++stopped_and_driving;
    std::this_thread::sleep_until(next);
  }
  const auto& c = link.client().counters();
  EXPECT_GE(c.stale_stops, before.stale_stops + 1);
  EXPECT_GE(c.stale_resumes, before.stale_resumes + 1);
  if (late + robot.stalls() == 0) EXPECT_GE(stopped_and_driving, 1u);
  EXPECT_EQ(robot.motor_speed(0), 100);
}

// The caller's drive deadline (the agent host's pose turning stale) stops the motors in the
// middle of the link's own wait, and fresh sensor packets do not start them again.
TEST(HilStream, TheDriveDeadlineStopsTheMotorsWithinTheStep) {
  PtyRobot robot;
  Link link(opts(robot.device(), false, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  run_steps(link, 300ms, 900ms, [](const StepResult&) {});
  ASSERT_EQ(robot.motor_speed(0), 100);
  const auto t0 = Clock::now();
  link.set_drive_deadline(t0 + 100ms);
  link.step({100, 100}, t0 + 300ms);  // the step's own wait runs past the deadline
  const auto stopped = link.client().counters().stale_stops;
  EXPECT_EQ(robot.motor_speed(0), 0) << "still driving at the end of the step";
  EXPECT_GE(stopped, 1u);
  link.set_drive_deadline(std::nullopt);
  link.step({100, 100}, Clock::now() + 300ms);
  EXPECT_EQ(robot.motor_speed(0), 100);
}

// While streaming, every speed command carries a lease (serial.md 5.3) that ends when the
// proximity it was computed on turns older than the bound. Sensor packets stop coming and every
// zero speed the host sends is lost on the way, yet the robot stops by itself at the bound plus
// the bytes' transit, not when the 500 ms watchdog runs out.
TEST(HilStream, TheRobotStopsItselfAtTheProximityBoundWhenEveryStopIsLost) {
  PtyRobot robot;
  const LinkOptions o = opts(robot.device(), false, true);
  Link link(o);
  ASSERT_TRUE(link.start()) << link.last_error();
  ASSERT_TRUE(link.streaming());
  run_steps(link, 100ms, 600ms, [](const StepResult&) {});
  ASSERT_EQ(robot.motor_speed(0), 100);
  ASSERT_TRUE(link.client().last_sample());
  // The stop (the lease ended, zero speeds: -'x' 1, -'D' 0 0) arrives as zero bytes.
  robot.rewrite_to_robot(std::string("\x88\x01\x00\xbc\x00\x00\x00\x00", 8), std::string(8, '\0'), 1000);
  robot.set_faults(0, 1.0, false, true);  // every robot -> host byte lost
  std::atomic<bool> watching{true};
  std::atomic<int64_t> stopped_at{0};  // steady clock ns
  std::thread watch([&] {
    while (watching && stopped_at == 0) {
      if (robot.motor_speed(0) == 0 && robot.motor_speed(1) == 0)
        stopped_at = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
      std::this_thread::sleep_for(1ms);
    }
  });
  run_steps(link, 100ms, 800ms, [](const StepResult&) {});
  watching = false;
  watch.join();
  robot.set_faults(0, 0);
  EXPECT_GE(link.client().counters().stale_stops, 1u) << "the host never tried to stop";
  EXPECT_LT(robot.rewrites_left(), 1000u) << "no zero speeds were sent";
  ASSERT_NE(stopped_at.load(), 0) << "the motors never stopped";
  // (Packets on their way when the faults began still arrive: the last one read is the last.)
  const auto sampled = std::chrono::duration_cast<std::chrono::nanoseconds>(
      link.client().last_sample()->time.time_since_epoch()).count();
  const double stopped_ms = (stopped_at.load() - sampled) * 1e-6;
  const double bound_ms = std::chrono::duration<double, std::milli>(o.max_prox_gap).count();
  std::cout << "  the robot stopped itself " << stopped_ms << " ms after the last sample (bound " << bound_ms
            << " ms, stalls " << robot.stalls() << ", zero speeds lost " << 1000 - robot.rewrites_left() << ")\n";
  EXPECT_LE(stopped_ms, robot.stalls() ? 400.0 : bound_ms + 20.0);
  EXPECT_GE(robot.with([](epuck_host* h) { return epuck_host_watchdog_trips(h); }), 1u) << "stopped by a command";
  // Shutdown leaves the watchdog at link.watchdog_ms, not at the last lease's few ms.
  ASSERT_TRUE(link.shutdown()) << link.last_error();
  EXPECT_EQ(robot.with([](epuck_host* h) { return epuck_host_watchdog_ms(h); }), o.client.watchdog_ms);
}
