// Link against the firmware core behind a pty, under the HIL's link faults (corrupted and
// dropped bytes, hang-ups): the client sets up again the camera, stream and watchdog it set,
// detects a garbage stream and heals it, and proximity stays within its bound or the motors
// stop. Each case runs polling in strips, polling whole images (a time-scaled run's strips) and
// streaming. Times are the robot's clock: mission time of a 1x run (a loaded machine slows it
// with the test).
#include <gtest/gtest.h>

#include <iostream>
#include <string>

#include "hil_steps.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using namespace agent::link::testing;

namespace {

enum class Mode { Strips, Whole, Stream };

std::string mode_name(const ::testing::TestParamInfo<Mode>& p) {
  return p.param == Mode::Strips ? "PollStrips" : p.param == Mode::Whole ? "PollWholeImages" : "Stream";
}

LinkOptions mode_opts(const std::string& dev, Mode m) {
  LinkOptions o = opts(dev, true, m == Mode::Stream);
  if (m == Mode::Whole) {  // one strip per image (as a x10 run gets): J is sent once
    o.client.camera_config.mode = 0;  // 16x16 grey: 259 bytes, a strip fits a step at 1x
    o.client.camera_config.width = 16;
    o.client.camera_config.height = 16;
    o.client.strip_rows = 16;
  }
  return o;
}

class HilLinkHealing : public ::testing::TestWithParam<Mode> {};

// Steps at 100 ms until `done()` or `limit`, noting the robot time of each image.
struct Stepper {
  PtyRobot& robot;
  Link& link;
  unsigned images = 0, late_starts = 0;
  double last_image_at = -1;

  template <class F>
  void run(Clock::duration limit, F&& done) {
    auto next = Clock::now();
    const auto end = next + limit;
    while (Clock::now() < end && !done()) {
      if (Clock::now() - next > 15ms) ++late_starts;
      next += 100ms;
      const StepResult r = link.step({100, 100}, next);
      if (r.image) {
        ++images;
        last_image_at = robot.robot_seconds();
      }
      std::this_thread::sleep_until(next);
    }
  }
  // Images go on at their usual rate (about 2.3/s, 3.4/s streaming; a 16x16 grey image
  // more): at least 4 in 3 s, one forgiven per stall of a loaded machine.
  void expect_images_keep_coming() {
    const unsigned before = images, stalls = robot.stalls() + late_starts;
    run(3s, [] { return false; });
    EXPECT_GE(images - before + (robot.stalls() + late_starts - stalls), 4u);
  }
  // Robot time from `t0` to the first image after it (a large value if none came).
  double first_image_after(double t0, Clock::duration limit) {
    const unsigned before = images;
    run(limit, [&] { return images > before; });
    return images > before ? last_image_at - t0 : 1e9;
  }
};

void print(const char* what, const Link& link, const PtyRobot& robot) {
  const auto& c = link.counters();
  std::cout << "  " << what << ": images " << c.images << " bad " << c.bad_images << " garbage " << c.garbage
            << " timeouts " << c.timeouts << " garbage streams " << c.garbage_streams << " heals " << c.heals
            << " reconnects " << c.reconnects << " stale stops " << c.stale_stops << " stalls " << robot.stalls()
            << " strips/image " << link.client().strips_per_image() << " shrinks " << link.strip_shrinks()
            << (link.images_blocked() ? " blocked" : "") << " strip "
            << std::chrono::duration<double, std::milli>(link.client().predicted_strip()).count() << " ms"
            << " budget " << link.client().stream_budget() << " B/s" << (link.client().budget_ramping() ? " ramping" : "")
            << (link.last_error().empty() ? "" : "; last error: " + link.last_error())
            << (link.client().heal_reason().empty() ? "" : "; last heal: " + link.client().heal_reason()) << "\n";
}

}  // namespace

INSTANTIATE_TEST_SUITE_P(Modes, HilLinkHealing, ::testing::Values(Mode::Strips, Mode::Whole, Mode::Stream), mode_name);

// Issue 14: four corrupted host -> robot bytes left the agent discarding images for 100 s.
TEST_P(HilLinkHealing, CorruptedBytesThenCleanLinkImagesFlowAgainWithin1s) {
  PtyRobot robot;
  Link link(mode_opts(robot.device(), GetParam()));
  ASSERT_TRUE(link.start()) << link.last_error();
  Stepper st{robot, link};
  ASSERT_LT(st.first_image_after(robot.robot_seconds(), 3s), 3.0) << "no image on a clean link";
  // At least four bytes corrupted, the stream's few host bytes included (a higher rate there).
  robot.set_faults(GetParam() == Mode::Stream ? 2e-2 : 3e-3, 0);
  const auto faults_from = Clock::now();
  st.run(20s, [&] { return robot.corrupted() >= 4 && Clock::now() - faults_from > 2s; });
  robot.set_faults(0, 0);
  ASSERT_GE(robot.corrupted(), 4u);
  const double clean = robot.robot_seconds();
  print("after the corruption", link, robot);
  const double took = st.first_image_after(clean, 5s);
  print("after the clean link", link, robot);
  EXPECT_LE(took, 1.0) << "first image " << took << " s of robot time after the link was clean";
  st.expect_images_keep_coming();
  EXPECT_EQ(link.state(), LinkState::Up) << link.last_error();
  EXPECT_EQ(link.camera_off_reason(), "");
}

// Issue 14: drops did the same, and after the reconnect the camera stayed off.
TEST_P(HilLinkHealing, DropsThenReconnectCameraBackOn) {
  PtyRobot robot;
  Link link(mode_opts(robot.device(), GetParam()));
  ASSERT_TRUE(link.start()) << link.last_error();
  Stepper st{robot, link};
  ASSERT_LT(st.first_image_after(robot.robot_seconds(), 3s), 3.0) << "no image on a clean link";
  robot.set_faults(0, 5e-3, true, true);
  st.run(2s, [] { return false; });
  robot.hang_up();  // the radio drops out, with bytes still being lost
  st.run(400ms, [] { return false; });
  robot.reconnect();
  st.run(600ms, [] { return false; });  // connecting through a lossy link
  robot.set_faults(0, 0);
  ASSERT_GE(robot.dropped(), 4u);
  st.run(10s, [&] { return link.state() == LinkState::Up; });
  ASSERT_EQ(link.state(), LinkState::Up) << link.last_error();
  const double up = robot.robot_seconds();
  print("drops and reconnect", link, robot);
  const double took = st.first_image_after(up, 5s);
  EXPECT_LE(took, 1.0) << "first image " << took << " s of robot time after the link was back";
  EXPECT_GE(link.counters().reconnects, 1u);
  EXPECT_EQ(link.camera_off_reason(), "");
  st.expect_images_keep_coming();
}

// A corrupted byte changed the robot's camera or stream set-up: the images that follow do not
// fit. The client notices (a garbage stream), counts it, says why and sets it up again. Polling,
// a digit of three J lines in a row flips (the J that follows each bad strip cannot mend it);
// streaming, a -'s' that drops the camera reaches the robot.
TEST_P(HilLinkHealing, GarbageStreamDetectedAndLogged) {
  PtyRobot robot;
  Link link(mode_opts(robot.device(), GetParam()));
  ASSERT_TRUE(link.start()) << link.last_error();
  Stepper st{robot, link};
  ASSERT_LT(st.first_image_after(robot.robot_seconds(), 3s), 3.0) << "no image on a clean link";
  // The width of the next three J lines: '0' ^ 0x01 = '1', '6' ^ 0x01 = '7'.
  if (GetParam() == Mode::Strips) robot.rewrite_to_robot("J,1,40,", "J,1,41,", 3);
  if (GetParam() == Mode::Whole) robot.rewrite_to_robot("J,0,16,", "J,0,17,", 3);
  double changed = robot.robot_seconds();
  if (GetParam() == Mode::Stream) {
    const std::vector<uint8_t> cmd{0x8d, 20, 0x03, 0x00};
    robot.with([&](epuck_host* h) { return epuck_host_uart_in(h, cmd.data(), cmd.size()); });
  } else {  // the J lines are resent every reassert period: wait for the corrupted ones
    st.run(5s, [&] { return robot.rewrites_left() == 0; });
    ASSERT_EQ(robot.rewrites_left(), 0u);
    changed = robot.robot_seconds();
  }
  const double took = st.first_image_after(changed, 10s);
  print("set-up changed under the client", link, robot);
  // Healed within 1 s, so the first image comes 1 s after the change. The garbage itself never
  // makes the link split images finer (a poll or strip that resynchronised is not timed). If a
  // loaded machine did (a stalled robot thread or late test steps: polls slow for real), the
  // image itself takes a step (0.1 s) per strip: that time is the load's, not the healing's.
  const bool loaded = robot.stalls() + st.late_starts > 0;
  if (!loaded) EXPECT_EQ(link.strip_shrinks(), 0u) << "strips/image " << link.client().strips_per_image();
  const double image_s = loaded && link.strip_shrinks() ? 0.1 * link.client().strips_per_image() : 0.0;
  EXPECT_LE(took, 1.0 + image_s) << "first image " << took << " s of robot time after the set-up changed";
  EXPECT_GE(link.counters().garbage_streams, 1u);
  EXPECT_GE(link.counters().heals, 1u);
  EXPECT_NE(link.client().heal_reason().find("garbage stream"), std::string::npos) << link.client().heal_reason();
  EXPECT_EQ(link.state(), LinkState::Up) << link.last_error();
  st.expect_images_keep_coming();
}

// While bytes are corrupted and lost both ways, the motors never run on proximity older than
// the bound (plus the few ms the zero speeds take to arrive): checked before every step.
TEST_P(HilLinkHealing, ProxAgeBoundKeptOrMotorsStopped) {
  PtyRobot robot;
  LinkOptions o = mode_opts(robot.device(), GetParam());
  Link link(o);
  ASSERT_TRUE(link.start()) << link.last_error();
  robot.set_faults(5e-3, 5e-3, true, true);
  auto next = Clock::now();
  const auto end = next + 4s;
  unsigned checks = 0, driving_stale = 0, late_starts = 0;
  double worst_ms = 0;
  while (Clock::now() < end) {
    if (Clock::now() - next > 15ms) ++late_starts;
    next += 100ms;
    link.step({300, 300}, next);
    std::this_thread::sleep_until(next - 2ms);
    const auto s = link.client().last_sample();
    const bool driving = robot.motor_speed(0) != 0 || robot.motor_speed(1) != 0;
    const auto age = s ? Clock::now() - s->time : Clock::duration::max();
    ++checks;
    if (driving && age > o.max_prox_gap + 15ms) {
      ++driving_stale;
      worst_ms = std::max(worst_ms, std::chrono::duration<double, std::milli>(age).count());
    }
    std::this_thread::sleep_until(next);
  }
  robot.set_faults(0, 0);
  print("faults both ways", link, robot);
  std::cout << "  " << driving_stale << " of " << checks << " checks drove on stale proximity (worst "
            << worst_ms << " ms)\n";
  EXPECT_GT(robot.corrupted() + robot.dropped(), 10u);
  // A stalled test process excuses one check each (the robot thread may not have run either).
  EXPECT_LE(driving_stale, robot.stalls() + late_starts);
}
