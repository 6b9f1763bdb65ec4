// Link against the firmware core behind a pty: images stream in strips while proximity stays
// fresh, at 1x, in a time-scaled run, and over a slow radio where proximity wins.
#include <gtest/gtest.h>

#include "hil_steps.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using namespace agent::link::testing;

namespace {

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
  // Strips are sized in mission time, as at 1x: 8 (in wall time at x4 it would be 32).
  EXPECT_EQ(link.client().strips_per_image(), 8u);
  unsigned images = 0;
  const unsigned stalls = run_steps(link, 25ms, 2s, [&](const StepResult& r) { images += r.image ? 1 : 0; }) + robot.stalls();
  std::cout << "  x4: " << images << " images in 2 s, " << link.client().strips_per_image()
            << " strips each, worst gap " << std::chrono::duration<double, std::milli>(link.worst_prox_gap()).count()
            << " ms wall, " << link.late_polls() << " polls over 25 ms\n";
  // A stall makes a poll late and the link then splits images finer (as it should), so on a
  // loaded machine there may be more strips and fewer images; without stalls neither.
  if (stalls == 0) {
    EXPECT_EQ(link.client().strips_per_image(), 8u);
    EXPECT_GE(images, 10u);                           // ~4 x 2.3 images/s
  } else {
    EXPECT_GE(link.client().strips_per_image(), 8u);
    EXPECT_GE(images, 1u);
  }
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
