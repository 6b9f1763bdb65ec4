// 16-bit step counter unwrapping: wrap-around in both directions and rebasing after a reboot.
#include <gtest/gtest.h>

#include <random>

#include "agent_host/link/step_counter.hpp"

using agent::link::StepCounter;

TEST(StepCounter, UnwrapsForwardAndBackwardAcrossTheWrap) {
  StepCounter c;
  EXPECT_EQ(c.update(32700), 0);
  EXPECT_EQ(c.update(-32736), 100);  // 32767 -> -32768 is one step
  EXPECT_EQ(c.update(32700), 0);
  EXPECT_EQ(c.update(32000), -700);
}

TEST(StepCounter, FollowsARandomWalkOfRealisticSteps) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> step(-1000, 1000);  // at most 1000 steps/s per 1 s poll
  StepCounter c;
  int64_t truth = 12345;
  c.update(static_cast<int16_t>(truth));
  for (int i = 0; i < 20000; ++i) {
    const int64_t before = truth;
    truth += step(rng);
    const auto raw = static_cast<int16_t>(static_cast<uint16_t>(truth & 0xFFFF));
    ASSERT_EQ(c.update(raw), truth - 12345) << "after " << before;
  }
}

TEST(StepCounter, RebaseKeepsTheTotalAndIgnoresTheJump) {
  StepCounter c;
  c.update(100);
  c.update(600);
  c.rebase();                    // e.g. the robot rebooted and counts from 0 again
  EXPECT_EQ(c.update(0), 500);
  EXPECT_EQ(c.update(40), 540);
}
