// BusInbox: malformed bus payloads are counted per reason and dropped (never thrown); poses
// are keyed by the key's robot id; maps never go back to an older revision; run events.
#include <gtest/gtest.h>

#include <random>

#include "bus_inbox.hpp"

using namespace agent_host::app;
namespace bus = mas::bus;

namespace {

std::vector<uint8_t> pose_bytes(uint16_t id, float x) {
  bus::Pose p;
  p.robot_id = id;
  p.seq = 1;
  p.stamp = 100.0;
  p.x = x;
  p.z = 50;
  p.tracking_valid = true;
  return bus::encode(p);
}

std::vector<uint8_t> map_bytes(uint32_t seq, uint32_t epoch = 0x5e) {
  bus::MapMsg m;
  m.seq = seq;
  m.epoch = epoch;
  m.rows = 4;
  m.cols = 6;
  m.occupancy.assign(24, 127);
  return bus::encode(m);
}

std::vector<uint8_t> event_bytes(uint32_t seq, uint8_t kind, uint16_t robot = bus::kNoRobot,
                                 uint32_t epoch = 0x5e) {
  bus::Event e;
  e.seq = seq;
  e.epoch = epoch;
  e.event = kind;
  e.robot_id = robot;
  return bus::encode(e);
}

}  // namespace

TEST(BusInbox, MalformedPayloadsAreCountedByReasonAndDropped) {
  RejectCounter rejects;
  BusInbox inbox(2, "mas", rejects);
  std::mt19937 rng(3);
  for (int i = 0; i < 500; ++i) {  // random garbage of every length
    std::vector<uint8_t> junk(rng() % 80);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    inbox.on_pose("mas/pose/2", junk.data(), junk.size(), 0);
    inbox.on_map(junk.data(), junk.size(), 0);
    inbox.on_event(junk.data(), junk.size());
  }
  auto good = pose_bytes(2, 10);
  auto short_pose = std::vector<uint8_t>(good.begin(), good.end() - 1);
  inbox.on_pose("mas/pose/2", short_pose.data(), short_pose.size(), 0);
  auto as_map = pose_bytes(2, 10);
  inbox.on_map(as_map.data(), as_map.size(), 0);
  const auto counts = rejects.snapshot();
  EXPECT_GE(counts.at("bad_size"), 1u);
  EXPECT_GE(counts.at("bad_kind"), 1u);
  EXPECT_EQ(rejects.total(), 1502u);
  const auto s = inbox.snapshot(0, 10);
  EXPECT_FALSE(s.own);
  EXPECT_FALSE(s.new_map);
  EXPECT_EQ(s.poses + s.maps + s.events, 0u);
}

TEST(BusInbox, PosesAreTakenFromTheirOwnKeyOnly) {
  RejectCounter rejects;
  BusInbox inbox(2, "mas", rejects);
  auto own = pose_bytes(2, 10), peer = pose_bytes(5, 20), liar = pose_bytes(7, 30);
  inbox.on_pose("mas/pose/2", own.data(), own.size(), 1.0);
  inbox.on_pose("mas/pose/5", peer.data(), peer.size(), 1.0);
  inbox.on_pose("mas/pose/2", liar.data(), liar.size(), 1.0);  // robot 7's payload on 2's key
  EXPECT_EQ(rejects.snapshot().at("unknown_robot"), 1u);
  auto s = inbox.snapshot(1.5, 2.0);
  ASSERT_TRUE(s.own);
  EXPECT_FLOAT_EQ(s.own->pose.x, 10);
  ASSERT_EQ(s.peers.size(), 1u);
  EXPECT_EQ(s.peers[0].pose.robot_id, 5);
  EXPECT_TRUE(inbox.snapshot(4.0, 2.0).peers.empty());  // stale peer left out
}

TEST(BusInbox, MapsAreDeliveredOnceAndNeverGoBack) {
  RejectCounter rejects;
  BusInbox inbox(1, "mas", rejects);
  auto m5 = map_bytes(5), m4 = map_bytes(4), m6 = map_bytes(6);
  inbox.on_map(m5.data(), m5.size(), 0);
  auto s = inbox.snapshot(0, 1);
  ASSERT_TRUE(s.new_map);
  EXPECT_EQ(s.new_map->seq, 5u);
  EXPECT_FALSE(inbox.snapshot(0, 1).new_map);
  inbox.on_map(m4.data(), m4.size(), 0);  // the map/current reply arriving after a newer map
  EXPECT_FALSE(inbox.snapshot(0, 1).new_map);
  inbox.on_map(m6.data(), m6.size(), 0);
  EXPECT_EQ(inbox.snapshot(0, 1).new_map->seq, 6u);
  EXPECT_EQ(rejects.total(), 0u);
}

TEST(BusInbox, RunEventsStopAndRestart) {
  RejectCounter rejects;
  BusInbox inbox(3, "mas", rejects);
  auto start = event_bytes(1, bus::EVENT_START), done = event_bytes(2, bus::EVENT_COMPLETE);
  auto other = event_bytes(3, bus::EVENT_ROBOT_DROPPED, 4), me = event_bytes(4, bus::EVENT_ROBOT_DROPPED, 3);
  inbox.on_event(start.data(), start.size());
  EXPECT_FALSE(inbox.snapshot(0, 1).run.stop());
  inbox.on_event(done.data(), done.size());
  inbox.on_event(done.data(), done.size());  // event/last and the live event: counted once
  EXPECT_TRUE(inbox.snapshot(0, 1).run.complete);
  EXPECT_EQ(inbox.snapshot(0, 1).events, 2u);
  auto restart = event_bytes(5, bus::EVENT_START);
  inbox.on_event(restart.data(), restart.size());
  EXPECT_FALSE(inbox.snapshot(0, 1).run.stop());
  inbox.on_event(other.data(), other.size());
  EXPECT_FALSE(inbox.snapshot(0, 1).run.stop());
  inbox.on_event(me.data(), me.size());
  EXPECT_TRUE(inbox.snapshot(0, 1).run.dropped);
}

TEST(BusInbox, AnAgentsEscapeEventNeitherCountsNorHidesTheNextRunEvent) {
  RejectCounter rejects;
  BusInbox inbox(3, "mas", rejects);
  auto start = event_bytes(1, bus::EVENT_START), escape = event_bytes(2, bus::EVENT_ESCAPE, 4),
       done = event_bytes(2, bus::EVENT_COMPLETE);  // the server's seq 2 after another agent's seq 2
  inbox.on_event(start.data(), start.size());
  inbox.on_event(escape.data(), escape.size());
  EXPECT_EQ(inbox.snapshot(0, 1).events, 1u);
  inbox.on_event(done.data(), done.size());
  EXPECT_TRUE(inbox.snapshot(0, 1).run.complete);
  EXPECT_EQ(rejects.total(), 0u);
}

TEST(BusInbox, MapsOfARestartedServerAreTakenOnceItsOldEpochIsSilent) {
  // What broke: the server's map seq went backwards after a restart (674 after 700) and the
  // agent ignored its maps until the seq caught up.
  RejectCounter rejects;
  BusInbox inbox(1, "mas", rejects);
  auto before = map_bytes(700, 0xAAAA), after = map_bytes(674, 0xBBBB), next = map_bytes(675, 0xBBBB);
  inbox.on_map(before.data(), before.size(), 0);
  EXPECT_EQ(inbox.snapshot(0, 1).new_map->seq, 700u);
  inbox.on_map(after.data(), after.size(), 0.5);  // within the takeover window: not yet
  EXPECT_FALSE(inbox.snapshot(0, 1).new_map);
  EXPECT_EQ(rejects.snapshot().at("epoch_conflict"), 1u);
  inbox.on_map(after.data(), after.size(), bus::SeqTracker::kTakeoverS);
  auto s = inbox.snapshot(0, 1);
  ASSERT_TRUE(s.new_map);
  EXPECT_EQ(s.new_map->seq, 674u);
  EXPECT_EQ(s.server_restarts, 1u);
  inbox.on_map(next.data(), next.size(), bus::SeqTracker::kTakeoverS + 0.1);
  EXPECT_EQ(inbox.snapshot(0, 1).new_map->seq, 675u);
  EXPECT_EQ(rejects.total(), 1u);
}

TEST(BusInbox, AForgedFreshEpochMapIsRefusedWhileTheServerPublishes) {
  // What broke: a forged map with a fresh epoch was taken for a restarted state server.
  RejectCounter rejects;
  BusInbox inbox(1, "mas", rejects);
  for (uint32_t seq = 1; seq <= 20; ++seq) {
    auto m = map_bytes(seq);
    inbox.on_map(m.data(), m.size(), seq * 0.1);
  }
  inbox.snapshot(0, 1);
  auto forged = map_bytes(5000, 0xF0F0), real = map_bytes(21), forged2 = map_bytes(7000, 0xF0F0);
  inbox.on_map(forged.data(), forged.size(), 2.05);
  EXPECT_FALSE(inbox.snapshot(0, 1).new_map);
  EXPECT_EQ(rejects.snapshot().at("epoch_conflict"), 1u);
  inbox.on_map(real.data(), real.size(), 2.1);
  EXPECT_EQ(inbox.snapshot(0, 1).new_map->seq, 21u);
  // One that slips in while the server is silent for a moment is undone by its next map.
  inbox.on_map(forged2.data(), forged2.size(), 3.6);
  EXPECT_EQ(inbox.snapshot(0, 1).new_map->seq, 7000u);
  auto real2 = map_bytes(22);
  inbox.on_map(real2.data(), real2.size(), 3.7);
  EXPECT_EQ(inbox.snapshot(0, 1).new_map->seq, 22u);
  EXPECT_EQ(inbox.snapshot(0, 1).server_restarts, 1u);
}

TEST(BusInbox, ForgedMapSequenceJumpDoesNotFreezeMaps) {
  // What broke: one valid map carrying a huge seq froze every agent's map counter.
  RejectCounter rejects;
  BusInbox inbox(1, "mas", rejects);
  auto m5 = map_bytes(5), huge = map_bytes(5 + 2000000000u), m6 = map_bytes(6);
  inbox.on_map(m5.data(), m5.size(), 0);
  inbox.snapshot(0, 1);
  inbox.on_map(huge.data(), huge.size(), 0);
  EXPECT_FALSE(inbox.snapshot(0, 1).new_map);
  EXPECT_EQ(rejects.snapshot().at("seq_jump"), 1u);
  inbox.on_map(m6.data(), m6.size(), 0);
  EXPECT_EQ(inbox.snapshot(0, 1).new_map->seq, 6u);
  // A forged seq a little ahead is taken (it cannot be told from lost maps), but the real
  // server's next maps take over after SeqTracker::kResyncAfter of them.
  auto near = map_bytes(6 + 999);
  inbox.on_map(near.data(), near.size(), 0);
  inbox.snapshot(0, 1);
  bool real_again = false;
  for (uint32_t seq = 7; seq < 7 + bus::SeqTracker::kResyncAfter; ++seq) {
    auto m = map_bytes(seq);
    inbox.on_map(m.data(), m.size(), 0);
    auto s = inbox.snapshot(0, 1);
    if (s.new_map && s.new_map->seq == seq) real_again = true;
  }
  EXPECT_TRUE(real_again);
}

TEST(BusInbox, RunEventsOfTwoSendersWithTheSameSeqBothCount) {
  RejectCounter rejects;
  BusInbox inbox(3, "mas", rejects);
  auto start = event_bytes(1, bus::EVENT_START, bus::kNoRobot, 0xAAAA);
  auto abort_tool = event_bytes(1, bus::EVENT_ABORT, bus::kNoRobot, 0xCCCC);  // the tool's seq 1
  inbox.on_event(start.data(), start.size());
  inbox.on_event(abort_tool.data(), abort_tool.size());
  EXPECT_TRUE(inbox.snapshot(0, 1).run.aborted);
  EXPECT_EQ(inbox.snapshot(0, 1).events, 2u);
}

TEST(BusInbox, TheToolsAbortAfterItsRobotDroppedEventIsNotTakenForARepeat) {
  // The tool publishes every event with seq 0 under its one epoch.
  RejectCounter rejects;
  BusInbox inbox(3, "mas", rejects);
  auto start = event_bytes(1, bus::EVENT_START, bus::kNoRobot, 0xAAAA);
  auto dropped = event_bytes(0, bus::EVENT_ROBOT_DROPPED, 2, 0xCCCC);
  auto abort_tool = event_bytes(0, bus::EVENT_ABORT, bus::kNoRobot, 0xCCCC);
  for (const auto* e : {&start, &dropped, &abort_tool}) inbox.on_event(e->data(), e->size());
  EXPECT_TRUE(inbox.snapshot(0, 1).run.aborted);
  EXPECT_EQ(inbox.snapshot(0, 1).events, 3u);
}
