// The receiver's sequence rule (SeqTracker): what broke was a restarted sender dropped as
// duplicates ("seq 0 after 114") and one forged sequence number freezing a receiver.
#include <gtest/gtest.h>

#include <string>

#include "mas_protocol/seq.hpp"

namespace bus = mas::bus;

TEST(SeqTracker, RestartedSenderIsRecognisedByItsNewEpoch) {
  bus::SeqTracker t;
  for (std::uint32_t s = 0; s < 115; ++s) ASSERT_TRUE(t.check(100, s).accept);
  auto v = t.check(200, 0);
  EXPECT_TRUE(v.accept);
  EXPECT_TRUE(v.restart);
  for (std::uint32_t s = 1; s < 108; ++s) ASSERT_TRUE(t.check(200, s).accept);
  EXPECT_EQ(t.restarts, 1u);
  EXPECT_EQ(t.duplicates, 0u);
  EXPECT_EQ(t.gaps, 0u);
}

TEST(SeqTracker, ForgedSequenceJumpDoesNotFreezeReceiver) {
  bus::SeqTracker t;
  for (std::uint32_t s = 0; s < 10; ++s) t.check(5, s);
  auto v = t.check(5, 9 + 999 + bus::SeqTracker::kMaxJump);
  EXPECT_FALSE(v.accept);
  EXPECT_EQ(std::string(v.reason), "seq_jump");
  for (std::uint32_t s = 10; s < 20; ++s) ASSERT_TRUE(t.check(5, s).accept);
  EXPECT_EQ(t.gaps, 0u);
  EXPECT_EQ(t.jumps, 1u);
}

TEST(SeqTracker, GapsDuplicatesAndWrapAround) {
  bus::SeqTracker t;
  t.check(1, 10);
  EXPECT_EQ(t.check(1, 13).gap, 2u);
  EXPECT_FALSE(t.check(1, 13 + 0x80000000u).accept);  // a fuzzed seq: no 2e9 gaps
  auto dup = t.check(1, 12);
  EXPECT_FALSE(dup.accept);
  EXPECT_EQ(std::string(dup.reason), "duplicate");
  EXPECT_TRUE(t.check(1, 14).accept);
  EXPECT_EQ(t.gaps, 2u);
  bus::SeqTracker w;
  w.check(3, 0xFFFFFFFFu);
  auto v = w.check(3, 0);
  EXPECT_TRUE(v.accept);
  EXPECT_EQ(v.gap, 0u);
}

TEST(SeqTracker, ARealSenderThatJumpedTakesOverAfterResyncAfterMessages) {
  bus::SeqTracker t;
  t.check(1, 0);
  const std::uint32_t far = 5 * bus::SeqTracker::kMaxJump;
  for (int k = 0; k < bus::SeqTracker::kResyncAfter - 1; ++k) EXPECT_FALSE(t.check(1, far + k).accept);
  auto v = t.check(1, far + bus::SeqTracker::kResyncAfter - 1);
  EXPECT_TRUE(v.accept);
  EXPECT_TRUE(v.resync);
  EXPECT_TRUE(t.check(1, far + bus::SeqTracker::kResyncAfter).accept);
  EXPECT_EQ(t.resyncs, 1u);
  EXPECT_EQ(t.gaps, 0u);
}
