// Link against the firmware core behind a pty: images stream in strips while proximity stays
// fresh, garbage is counted and survived, a hang-up reconnects, and shutdown stops the robot.
#include <gtest/gtest.h>

#include <thread>

#include "agent_host/link/link.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using agent::link::testing::PtyRobot;
using namespace std::chrono_literals;

namespace {

LinkOptions opts(const std::string& dev, bool camera) {
  LinkOptions o;
  o.client.device = dev;
  o.client.camera = camera;
  o.backoff_min = 100ms;
  return o;
}

// Camera pattern that encodes the sensor position of each pixel: byte 0 = sensor x / 8,
// byte 1 = sensor y / 8, so stitched strips can be checked against the full window.
void position_pattern(void*, const epuck_host_cam_req* req, uint8_t* dst, size_t) {
  for (unsigned r = 0; r < req->height; ++r)
    for (unsigned c = 0; c < req->width; ++c) {
      uint8_t* px = dst + 2 * (r * req->width + c);
      px[0] = static_cast<uint8_t>((req->x0 + c * req->zoom) / 8);
      px[1] = static_cast<uint8_t>((req->y0 + r * req->zoom) / 8);
    }
}

// Runs control steps at `period` for `duration`, like the executable's loop. Returns how many
// steps started more than 15 ms late (the test process was not scheduled: a loaded machine).
template <class F>
unsigned run_steps(Link& link, Clock::duration period, Clock::duration duration, F&& each) {
  auto next = Clock::now();
  const auto end = next + duration;
  unsigned late_starts = 0;
  while (Clock::now() < end) {
    if (Clock::now() - next > 15ms) ++late_starts;
    next += period;
    each(link.step({100, 100}, next));
    std::this_thread::sleep_until(next);
  }
  return late_starts;
}

}  // namespace

TEST(HilLink, ImagesStreamInStripsWithoutStarvingProximity) {
  PtyRobot robot;
  robot.with([](epuck_host* h) { epuck_host_set_camera(h, position_pattern, nullptr); return 0; });
  Link link(opts(robot.device(), true));
  ASSERT_TRUE(link.start()) << link.last_error();
  unsigned images = 0, samples = 0, steps = 0, polls = 0;
  std::optional<mas::serial::Image> last;
  const unsigned late_starts = run_steps(link, 100ms, 3s, [&](const StepResult& r) {
    ++steps;
    samples += r.sample ? 1 : 0;
    polls += r.polls;
    if (r.image) { ++images; last = r.image; }
  });
  std::cout << "  " << steps << " steps, " << images << " images, strips of "
            << link.client().strips_per_image() << " per image, worst proximity gap "
            << std::chrono::duration<double, std::milli>(link.worst_prox_gap()).count() << " ms, "
            << link.late_polls() << " of " << polls << " polls over 100 ms, " << robot.stalls() + late_starts
            << " stalls\n";
  // The schedule keeps every gap near 70 ms. A loaded machine can stall the process outright;
  // each stall the fixture or the loop saw excuses one miss (none happen on a quiet machine).
  const unsigned stalls = robot.stalls() + late_starts;
  EXPECT_EQ(samples, steps);
  EXPECT_GE(images + stalls, 5u);  // 40x40 RGB565 at about 2.3 images/s
  EXPECT_GE(polls + 2 * stalls, 2 * steps - 2);  // a mid-step poll splits the strips of every step
  EXPECT_LE(link.late_polls(), stalls);
  ASSERT_TRUE(last);
  ASSERT_EQ(last->width, 40);
  ASSERT_EQ(last->height, 40);
  for (unsigned r = 0; r < 40; r += 7)
    for (unsigned c = 0; c < 40; c += 9) {
      const uint8_t* px = last->pixels.data() + 2 * (r * 40 + c);
      ASSERT_EQ(px[0], 20 + c) << "col " << c;  // centred window: x0 = (640 - 320) / 2 = 160
      ASSERT_EQ(px[1], 10 + r) << "row " << r;  // y0 = (480 - 320) / 2 = 80
    }
  EXPECT_LE(link.counters().errors(), stalls);
}

TEST(HilLink, StripsFollowATimeScaledLink) {
  PtyRobot robot(4.0);  // a HIL mission at 4x: firmware and UART four times faster
  LinkOptions o = opts(robot.device(), true);
  o.client.time_scale = 4.0;
  o.max_prox_gap = 90ms / 4;
  o.margin = 2ms;
  o.stale_after = 100ms / 4;
  Link link(o);
  ASSERT_TRUE(link.start()) << link.last_error();
  unsigned images = 0;
  const unsigned stalls = run_steps(link, 25ms, 2s, [&](const StepResult& r) { images += r.image ? 1 : 0; }) + robot.stalls();
  std::cout << "  x4: " << images << " images in 2 s, " << link.client().strips_per_image()
            << " strips each, worst gap " << std::chrono::duration<double, std::milli>(link.worst_prox_gap()).count()
            << " ms wall, " << link.late_polls() << " polls over 25 ms\n";
  EXPECT_EQ(link.client().strips_per_image(), 8u);  // strips sized in mission time, as at 1x
  EXPECT_GE(images + stalls, 10u);                   // ~4 x 2.3 images/s
  // 100 ms of mission time is 25 ms of wall time here, where scheduling jitter of a loaded CI
  // machine weighs four times more: the exact bound is checked at 1x (above); here only that no
  // whole image (70 ms wall) ever sits between two polls.
  if (stalls == 0) {
    EXPECT_LT(link.worst_prox_gap(), 50ms);
  }
}

TEST(HilLink, ASlowRadioLinkKeepsProximityFirst) {
  PtyRobot robot(1.0, 40ms);  // Bluetooth-like: 40 ms before each byte reaches the host
  Link link(opts(robot.device(), true));
  ASSERT_TRUE(link.start()) << link.last_error();
  unsigned samples = 0, steps = 0, images = 0;
  const unsigned late_starts = run_steps(link, 100ms, 4s, [&](const StepResult& r) {
    ++steps;
    samples += r.sample ? 1 : 0;
    images += r.image ? 1 : 0;
  });
  const unsigned stalls = late_starts + robot.stalls();
  std::cout << "  40 ms latency: " << images << " images, " << link.client().strips_per_image() << " strips each, "
            << link.strip_shrinks() << " shrinks, blocked " << link.images_blocked() << ", worst gap "
            << std::chrono::duration<double, std::milli>(link.worst_prox_gap()).count() << " ms, " << link.late_polls()
            << " late polls\n";
  EXPECT_EQ(samples, steps);
  // Two polls already take ~85 ms of the 90 ms bound and a strip needs two more round trips
  // (J, then -'I'): images stop (the executable warns), proximity stays fresh.
  EXPECT_TRUE(link.images_blocked());
  EXPECT_EQ(images, 0u);
  EXPECT_LE(link.late_polls(), stalls);
}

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
