// The agent host's outbox of unacknowledged observations: what broke was observations published
// while the state server was down (robot 3's seqs 68-71) being lost although put() succeeded.
#include <gtest/gtest.h>

#include "mas_protocol/bus.hpp"
#include "obs_outbox.hpp"

namespace app = agent_host::app;
namespace bus = mas::bus;

namespace {

constexpr std::uint32_t kEpoch = 0xA9E7;

std::vector<std::uint8_t> obs(std::uint32_t seq) {
  bus::Observation o{3, seq, 100.0 + seq, {bus::ObsEntry{bus::SENSOR_PROX, 0, 10.5f, 20.5f}}};
  o.epoch = kEpoch;
  return bus::encode(o);
}

std::vector<std::uint8_t> ack(std::uint32_t next, std::vector<std::uint32_t> also = {},
                              std::uint32_t epoch = kEpoch, std::uint16_t robot = 3) {
  bus::ObsAck a{robot};
  a.obs_epoch = epoch;
  a.next_seq = next;
  for (std::uint32_t s : also) {
    std::uint32_t i = s - next - 1;
    a.acked[i / 8] |= static_cast<std::uint8_t>(1u << (i % 8));
  }
  return bus::encode(a);
}

std::vector<std::uint32_t> seqs(const std::vector<std::vector<std::uint8_t>>& payloads) {
  std::vector<std::uint32_t> out;
  for (const auto& p : payloads) out.push_back(bus::decode_as<bus::Observation>(p).value.seq);
  return out;
}

}  // namespace

TEST(ObsOutbox, AnAcknowledgementRemovesWhatItCoversAndNothingElse) {
  app::ObsOutbox box(3, kEpoch);
  app::RejectCounter rejects;
  for (std::uint32_t s = 0; s < 80; ++s) box.sent(s, obs(s), 1.0);
  auto a = ack(68, {72, 73, 79});
  box.on_ack(a.data(), a.size(), rejects);
  auto c = box.counts();
  EXPECT_EQ(c.acked, 71u);
  EXPECT_EQ(c.pending, 9u);  // 68-71 and 74-78
  auto other = ack(80, {}, kEpoch + 1);  // about another incarnation of this robot's host
  box.on_ack(other.data(), other.size(), rejects);
  EXPECT_EQ(box.counts().pending, 9u);
  EXPECT_EQ(rejects.total(), 0u);
}

TEST(ObsOutbox, ObservationsPublishedWhileTheServerIsDownArePublishedAgainAfterTheInterval) {
  app::ObsOutbox box(3, kEpoch, {512, 2.0, 3});
  app::RejectCounter rejects;
  for (std::uint32_t s = 66; s < 72; ++s) box.sent(s, obs(s), 10.0 + 0.1 * (s - 66));
  auto a = ack(68);
  box.on_ack(a.data(), a.size(), rejects);
  EXPECT_TRUE(box.due(11.9).empty());  // not yet 2 s old
  auto first = box.due(12.25);         // 68 (sent at 10.2) is due, 69 (10.3) not yet
  EXPECT_EQ(seqs(first), (std::vector<std::uint32_t>{68}));
  EXPECT_EQ(first[0], obs(68));        // the original bytes, epoch and seq
  auto more = box.due(12.6);           // rate-limited: at most 3 per call
  EXPECT_EQ(seqs(more), (std::vector<std::uint32_t>{69, 70, 71}));
  EXPECT_TRUE(box.due(13.0).empty());  // their clock restarted
  EXPECT_EQ(seqs(box.due(14.3)), (std::vector<std::uint32_t>{68}));
  auto all = ack(72);
  box.on_ack(all.data(), all.size(), rejects);
  EXPECT_TRUE(box.due(100.0).empty());
  EXPECT_EQ(box.counts().resent, 5u);
  EXPECT_EQ(box.counts().pending, 0u);
}

TEST(ObsOutbox, AFullOutboxDropsTheOldestAndCountsIt) {
  app::ObsOutbox box(3, kEpoch, {4, 2.0, 8});
  for (std::uint32_t s = 0; s < 6; ++s) box.sent(s, obs(s), 1.0);
  auto c = box.counts();
  EXPECT_EQ(c.pending, 4u);
  EXPECT_EQ(c.dropped, 2u);
  EXPECT_EQ(seqs(box.due(5.0)), (std::vector<std::uint32_t>{2, 3, 4, 5}));
}

TEST(ObsOutbox, MalformedAcknowledgementsAreRejectedAndCounted) {
  app::ObsOutbox box(3, kEpoch);
  app::RejectCounter rejects;
  box.sent(0, obs(0), 1.0);
  auto a = ack(1);
  std::vector<std::uint8_t> shorter(a.begin(), a.end() - 1);
  box.on_ack(shorter.data(), shorter.size(), rejects);
  auto o = obs(0);
  box.on_ack(o.data(), o.size(), rejects);  // an observation on the ack key
  auto other = ack(1, {}, kEpoch, 4);       // robot 4's on robot 3's key
  box.on_ack(other.data(), other.size(), rejects);
  auto by = rejects.snapshot();
  EXPECT_EQ(by["bad_size"], 1u);
  EXPECT_EQ(by["bad_kind"], 1u);
  EXPECT_EQ(by["bad_value"], 1u);
  EXPECT_EQ(box.counts().pending, 1u);
}
