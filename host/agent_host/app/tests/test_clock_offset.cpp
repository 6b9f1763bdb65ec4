// The clock-offset estimate of the agent host: the arithmetic of one exchange, best of a window,
// unknown without replies, drifting only beyond its uncertainty (as test_clock_offset.py).
#include <gtest/gtest.h>

#include "clock_offset.hpp"

using agent_host::app::OffsetEstimator;
using agent_host::app::OffsetSample;
using agent_host::app::OffsetStatus;
using agent_host::app::offset_sample;

TEST(ClockOffset, OneExchangeGivesOffsetAndRoundTrip) {
  const OffsetSample s = offset_sample(100.0, 102.51, 102.511, 100.021);  // 2.5 s ahead, 10 ms each way
  EXPECT_NEAR(s.offset, 2.5, 1e-9);
  EXPECT_NEAR(s.delay, 0.020, 1e-9);
  const OffsetSample asym = offset_sample(0.0, 2.53, 2.53, 0.040);  // 30 ms out, 10 ms back
  EXPECT_LE(std::abs(asym.offset - 2.5), asym.delay / 2 + 1e-12);
}

TEST(ClockOffset, EstimateIsTheLowestRoundTripOfTheWindow) {
  OffsetEstimator::Params p;
  p.window = 3;
  OffsetEstimator e(p);
  e.add({2.7, 0.4, 1.0});
  e.add({2.501, 0.002, 2.0});
  e.add({2.3, 0.3, 3.0});
  EXPECT_DOUBLE_EQ(e.estimate(3.0)->offset, 2.501);
  e.add({2.4, 0.2, 4.0});
  e.add({2.45, 0.1, 5.0});  // 2.501 has left the window
  EXPECT_DOUBLE_EQ(e.estimate(5.0)->offset, 2.45);
}

TEST(ClockOffset, UnknownWithoutARecentReply) {
  OffsetEstimator e;
  EXPECT_EQ(e.status(0.0), OffsetStatus::Unknown);
  e.add({1.0, 0.001, 5.0});
  EXPECT_EQ(e.status(14.9), OffsetStatus::Ok);
  EXPECT_FALSE(e.estimate(15.1));
  EXPECT_EQ(e.status(15.1), OffsetStatus::Unknown);
}

TEST(ClockOffset, ARunawayClockDriftsAndJitterDoesNot) {
  OffsetEstimator::Params p;
  p.window = 2;
  OffsetEstimator steady(p), running(p);
  for (int k = 0; k < 60; ++k) {
    const double t = k;
    steady.add({2.5 + (k % 2 ? 0.002 : -0.002), 0.004, t});
    running.add({2.5 + 0.005 * t, 0.002, t});
  }
  EXPECT_EQ(steady.status(59.0), OffsetStatus::Ok);
  EXPECT_EQ(*steady.drift(), 0.0);
  EXPECT_EQ(running.status(59.0), OffsetStatus::Drifting);
  EXPECT_NEAR(*running.drift(), 0.005, 0.0005);
}
