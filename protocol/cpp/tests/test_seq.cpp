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

// Task of issue 14: a forged seq + 999 (within max_jump) is a forward step; without a window
// the real sender's next ones are behind it, and resync_after of them re-anchor it back.
TEST(SeqTracker, ForgedJumpWithinMaxJumpIsReanchoredBackByTheRealSender) {
  bus::SeqTracker t;
  for (std::uint32_t s = 0; s < 10; ++s) t.check(5, s);
  EXPECT_TRUE(t.check(5, 9 + 999).accept);
  for (int k = 0; k < bus::SeqTracker::kResyncAfter - 1; ++k) EXPECT_FALSE(t.check(5, 10 + k).accept);
  EXPECT_TRUE(t.check(5, 10 + bus::SeqTracker::kResyncAfter - 1).resync);
  EXPECT_EQ(t.last(), 10u + bus::SeqTracker::kResyncAfter - 1);
  for (std::uint32_t s = 10 + bus::SeqTracker::kResyncAfter; s < 1100; ++s) ASSERT_TRUE(t.check(5, s).accept);
}

// What broke: a forged observation with a fresh epoch made the receiver reset (and the real
// sender's next one reset it again), so the counters said "restarted" twice per forgery.
TEST(SeqTracker, ForgedEpochWhileTheSenderIsLiveIsRejectedAsEpochConflict) {
  bus::SeqTracker t;
  for (std::uint32_t s = 0; s < 10; ++s) ASSERT_TRUE(t.check(7, s, 0.5 * s).accept);
  auto v = t.check(0xF0F0, 123, 4.6);  // 0.1 s after the real one
  EXPECT_FALSE(v.accept);
  EXPECT_EQ(std::string(v.reason), "epoch_conflict");
  for (std::uint32_t s = 10; s < 20; ++s) ASSERT_TRUE(t.check(7, s, 0.5 * s).accept);
  EXPECT_EQ(t.restarts, 0u);
  EXPECT_EQ(t.conflicts, 1u);
  EXPECT_EQ(t.gaps, 0u);
  EXPECT_EQ(*t.epoch(), 7u);
}

TEST(SeqTracker, NewEpochTakesOverAfterTakeoverSOfSilenceAndTheOldOneIsThenStale) {
  bus::SeqTracker t(bus::SeqTracker::kMaxJump, bus::SeqTracker::kResyncAfter, 1.0);
  for (std::uint32_t s = 0; s < 5; ++s) t.check(1, s, 0.25 * s);
  EXPECT_FALSE(t.check(2, 0, 1.5).accept);  // 0.5 s after the old one's last: a conflict
  auto v = t.check(2, 0, 2.0);              // the restarted sender, 1 s after the old one's last
  EXPECT_TRUE(v.accept);
  EXPECT_TRUE(v.restart);
  for (std::uint32_t s = 1; s < 5; ++s) ASSERT_TRUE(t.check(2, s, 2.0 + 0.25 * s).accept);
  auto old = t.check(1, 5, 3.1);  // a late one of the old incarnation
  EXPECT_FALSE(old.accept);
  EXPECT_EQ(std::string(old.reason), "stale_epoch");
  EXPECT_EQ(t.stale, 1u);
  EXPECT_EQ(t.conflicts, 1u);
  EXPECT_EQ(t.restarts, 1u);
  EXPECT_TRUE(t.check(2, 5, 3.25).accept);
}

TEST(SeqTracker, ForgedEpochAfterASilenceIsUndoneByTheRealSendersNextMessage) {
  bus::SeqTracker t;
  for (std::uint32_t s = 0; s < 5; ++s) t.check(1, s, 2.0 * s);  // one message per 2 s
  EXPECT_TRUE(t.check(0xBAD, 77, 9.0).restart);                    // silent 1 s: taken over
  auto v = t.check(1, 5, 10.0);
  EXPECT_TRUE(v.accept);
  EXPECT_TRUE(v.reclaim);
  EXPECT_EQ(v.gap, 0u);                                            // its seq state came back
  EXPECT_EQ(*t.epoch(), 1u);
  EXPECT_FALSE(t.check(0xBAD, 78, 10.2).accept);
  EXPECT_EQ(t.reclaims, 1u);
  EXPECT_EQ(t.gaps, 0u);
}

TEST(SeqTracker, WithoutATimeAnotherEpochTakesOverAtOnce) {
  bus::SeqTracker t;
  t.check(1, 0, 0.0);
  t.check(1, 1, 0.1);
  EXPECT_TRUE(t.check(2, 0).restart);
  for (std::uint32_t s = 1; s < 5; ++s) ASSERT_TRUE(t.check(2, s).accept);
  EXPECT_TRUE(t.check(3, 0).restart);
  EXPECT_EQ(t.restarts, 2u);
}
