// Polling with the camera switched off because strips did not fit between polls: the link
// checks the round trip again and turns the camera back on once it fits (with hysteresis), and
// its reason says why the link polls (against the real firmware core behind a pty).
#include <gtest/gtest.h>

#include <iostream>

#include "agent_host/link/link.hpp"
#include "hil_steps.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using agent::link::testing::PtyRobot;
using agent::link::testing::opts;
using agent::link::testing::run_steps;

TEST(HilCameraRecheck, CameraBackOnWhenTheRoundTripImprovesNotBefore) {
  PtyRobot robot(1.0, 40ms);  // Bluetooth-like latency: two polls take most of the 90 ms bound
  LinkOptions o = opts(robot.device(), true);  // our firmware, polling forced (stream rate 0)
  o.recheck_blocked = 2s;
  Link link(o);
  ASSERT_TRUE(link.start()) << link.last_error();
  run_steps(link, 100ms, 3s, [](const StepResult&) {});
  ASSERT_TRUE(link.images_blocked());
  const std::string why = link.camera_off_reason();
  EXPECT_NE(why.find("polling forced (link.stream_rate_hz = 0) on our firmware"), std::string::npos) << why;
  EXPECT_EQ(why.find("stock"), std::string::npos) << why;
  // Still slow: two re-checks keep it off.
  run_steps(link, 100ms, 4500ms, [](const StepResult&) {});
  EXPECT_TRUE(link.images_blocked());
  EXPECT_EQ(link.images_resumed(), 0u);
  EXPECT_EQ(link.images_blocked_count(), 1u);
  // The round trip improves (a better radio channel): strips fit again.
  robot.set_latency(0ms);
  unsigned images = 0;
  const unsigned late = run_steps(link, 100ms, 6s, [&](const StepResult& r) { images += r.image ? 1 : 0; });
  std::cout << "  after the latency dropped: " << images << " images, resumed " << link.images_resumed()
            << ", blocked " << link.images_blocked_count() << " times, poll "
            << std::chrono::duration<double, std::milli>(link.client().predicted_poll()).count() << " ms\n";
  EXPECT_FALSE(link.images_blocked()) << link.camera_off_reason();
  EXPECT_EQ(link.images_resumed(), 1u);
  EXPECT_TRUE(link.camera_off_reason().empty()) << link.camera_off_reason();
  EXPECT_GE(images + 2 * late + 2 * robot.stalls(), 3u) << "late " << late << " stalls " << robot.stalls();
}
