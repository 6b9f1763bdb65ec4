// BusInbox: malformed bus payloads are counted per reason and dropped (never thrown); poses
// are keyed by the key's robot id; maps never go back to an older revision, and another epoch
// takes over only from a silent one; run events.
#include <gtest/gtest.h>

#include <random>

#include "bus_inbox.hpp"

using namespace agent_host::app;
namespace bus = mas::bus;

namespace {

constexpr uint32_t kServer = 0x5e;  // the state server's epoch

// One agent (robot 3) and the payloads the bus brings it; `now` is mission s.
class BusInboxTest : public ::testing::Test {
 protected:
  static constexpr uint16_t kRobot = 3;

  void pose(const std::string& key, uint16_t id, float x, double now = 1.0, double stamp = 100.0) {
    bus::Pose p;
    p.robot_id = id;
    p.seq = 1;
    p.stamp = stamp;
    p.x = x;
    p.z = 50;
    p.tracking_valid = true;
    const auto b = bus::encode(p);
    inbox.on_pose(key, b.data(), b.size(), now);
  }
  void map(uint32_t seq, double now = 0, uint32_t epoch = kServer) {
    bus::MapMsg m;
    m.seq = seq;
    m.epoch = epoch;
    m.rows = 4;
    m.cols = 6;
    m.occupancy.assign(24, 127);
    const auto b = bus::encode(m);
    inbox.on_map(b.data(), b.size(), now);
  }
  void event(uint32_t seq, uint8_t kind, uint16_t robot = bus::kNoRobot, uint32_t epoch = kServer) {
    bus::Event e;
    e.seq = seq;
    e.epoch = epoch;
    e.event = kind;
    e.robot_id = robot;
    const auto b = bus::encode(e);
    inbox.on_event(b.data(), b.size());
  }
  // The seq of the map this step gets (0: none new); takes it, as a control step does.
  uint32_t new_map() {
    const auto s = inbox.snapshot(0, 1);
    return s.new_map ? s.new_map->seq : 0;
  }
  RunState run() { return inbox.snapshot(0, 1).run; }
  uint64_t rejected(const std::string& why) {
    const auto c = rejects.snapshot();
    return c.count(why) ? c.at(why) : 0;
  }

  RejectCounter rejects;
  BusInbox inbox{kRobot, "mas", rejects};
};

}  // namespace

TEST_F(BusInboxTest, MalformedPayloadsAreCountedByReasonAndDropped) {
  std::mt19937 rng(3);
  for (int i = 0; i < 500; ++i) {  // random garbage of every length
    std::vector<uint8_t> junk(rng() % 80);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    inbox.on_pose("mas/pose/3", junk.data(), junk.size(), 0);
    inbox.on_map(junk.data(), junk.size(), 0);
    inbox.on_event(junk.data(), junk.size());
  }
  bus::Pose p;
  p.robot_id = kRobot;
  auto good = bus::encode(p);
  auto short_pose = std::vector<uint8_t>(good.begin(), good.end() - 1);
  inbox.on_pose("mas/pose/3", short_pose.data(), short_pose.size(), 0);
  inbox.on_map(good.data(), good.size(), 0);  // a pose where a map belongs
  EXPECT_GE(rejected("bad_size"), 1u);
  EXPECT_GE(rejected("bad_kind"), 1u);
  EXPECT_EQ(rejects.total(), 1502u);
  const auto s = inbox.snapshot(0, 10);
  EXPECT_FALSE(s.own);
  EXPECT_FALSE(s.new_map);
  EXPECT_EQ(s.poses + s.maps + s.events, 0u);
}

TEST_F(BusInboxTest, PosesAreTakenFromTheirOwnKeyOnly) {
  pose("mas/pose/3", 3, 10);
  pose("mas/pose/5", 5, 20);
  pose("mas/pose/3", 7, 30);  // robot 7's payload on 3's key
  EXPECT_EQ(rejected("unknown_robot"), 1u);
  auto s = inbox.snapshot(1.5, 2.0);
  ASSERT_TRUE(s.own);
  EXPECT_FLOAT_EQ(s.own->pose.x, 10);
  ASSERT_EQ(s.peers.size(), 1u);
  EXPECT_EQ(s.peers[0].pose.robot_id, 5);
  EXPECT_TRUE(inbox.snapshot(4.0, 2.0).peers.empty());  // stale peer left out
  ASSERT_TRUE(inbox.own_pose());                         // the own pose between snapshots
  EXPECT_FLOAT_EQ(inbox.own_pose()->pose.x, 10);
}

TEST_F(BusInboxTest, AForgedPoseFarFromTheRobotIsRejectedWhileItsRealPosesGoOn) {
  // The soak's hostile peer: one pose with a fresh stamp at a point the robot cannot have
  // reached. It must not move the robot (it drove on one for 0.3 s while its bridge restarted).
  pose("mas/pose/3", 3, 10, 1.0, 100.0);
  pose("mas/pose/3", 3, 90, 1.1, 100.5);   // 80 cm in 0.5 s: at most 13 x 0.5 + 10
  EXPECT_EQ(rejected("implausible_pose"), 1u);
  ASSERT_TRUE(inbox.own_pose());
  EXPECT_FLOAT_EQ(inbox.own_pose()->pose.x, 10);
  pose("mas/pose/3", 3, 12, 1.2, 100.6);   // the real one, 2 cm on
  EXPECT_FLOAT_EQ(inbox.own_pose()->pose.x, 12);
  pose("mas/pose/3", 3, 30, 1.3, 102.0);   // 18 cm in 1.4 s: within 13 x 1.4 + 10
  EXPECT_FLOAT_EQ(inbox.own_pose()->pose.x, 30);
  EXPECT_EQ(rejected("implausible_pose"), 1u);
}

TEST_F(BusInboxTest, ARobotPutDownElsewhereIsTakenAfterThreeConsistentPoses) {
  pose("mas/pose/3", 3, 10, 1.0, 100.0);
  pose("mas/pose/3", 3, 100, 1.01, 100.01);
  pose("mas/pose/3", 3, 100.2f, 1.02, 100.02);
  EXPECT_FLOAT_EQ(inbox.own_pose()->pose.x, 10);      // two far ones: not yet
  pose("mas/pose/3", 3, 100.4f, 1.03, 100.03);
  EXPECT_FLOAT_EQ(inbox.own_pose()->pose.x, 100.4f);  // the third re-anchors
  EXPECT_EQ(rejected("implausible_pose"), 2u);
  // Far ones that do not agree with one another never re-anchor.
  pose("mas/pose/3", 3, 10, 1.1, 100.1);
  pose("mas/pose/3", 3, 60, 1.2, 100.2);
  pose("mas/pose/3", 3, 20, 1.3, 100.3);
  EXPECT_FLOAT_EQ(inbox.own_pose()->pose.x, 100.4f);
  EXPECT_EQ(rejected("implausible_pose"), 5u);
}

TEST_F(BusInboxTest, MapsAreDeliveredOnceAndNeverGoBack) {
  map(5);
  EXPECT_EQ(new_map(), 5u);
  EXPECT_EQ(new_map(), 0u);
  map(4);  // the map/current reply arriving after a newer map
  EXPECT_EQ(new_map(), 0u);
  map(6);
  EXPECT_EQ(new_map(), 6u);
  EXPECT_EQ(rejects.total(), 0u);
}

TEST_F(BusInboxTest, RunEventsStopAndRestart) {
  event(1, bus::EVENT_START);
  EXPECT_FALSE(run().stop());
  event(2, bus::EVENT_COMPLETE);
  event(2, bus::EVENT_COMPLETE);  // event/last and the live event: counted once
  EXPECT_TRUE(run().complete);
  EXPECT_EQ(inbox.snapshot(0, 1).events, 2u);
  event(5, bus::EVENT_START);
  EXPECT_FALSE(run().stop());
  event(3, bus::EVENT_ROBOT_DROPPED, 4);
  EXPECT_FALSE(run().stop());
  event(4, bus::EVENT_ROBOT_DROPPED, kRobot);
  EXPECT_TRUE(run().dropped);
}

TEST_F(BusInboxTest, AnAgentsEscapeEventNeitherCountsNorHidesTheNextRunEvent) {
  event(1, bus::EVENT_START);
  event(2, bus::EVENT_ESCAPE, 4);
  EXPECT_EQ(inbox.snapshot(0, 1).events, 1u);
  event(2, bus::EVENT_COMPLETE);  // the server's seq 2 after another agent's seq 2
  EXPECT_TRUE(run().complete);
  EXPECT_EQ(rejects.total(), 0u);
}

TEST_F(BusInboxTest, MapsOfARestartedServerAreTakenOnceItsOldEpochIsSilent) {
  // What broke first: the server's map seq went backwards after a restart (674 after 700) and
  // the agent ignored its maps until the seq caught up. A restart takes at least the takeover
  // window of silence; the new server's maps are taken within that window of the old one's last.
  constexpr double kLast = 3.0, kWindow = bus::SeqTracker::kTakeoverS;
  for (uint32_t seq = 671; seq <= 700; ++seq) map(seq, kLast - (700 - seq) * 0.1, 0xAAAA);
  EXPECT_EQ(new_map(), 700u);
  double taken_at = -1;
  for (uint32_t k = 0; k < 30 && taken_at < 0; ++k) {  // the new server from 0.2 s after the last
    const double t = kLast + 0.2 + k * 0.1;
    map(674 + k, t, 0xBBBB);
    if (new_map() == 674 + k) taken_at = t;
  }
  ASSERT_GT(taken_at, 0) << "the restarted server's maps were never taken";
  EXPECT_LE(taken_at, kLast + kWindow + 0.1 + 1e-9);
  EXPECT_EQ(inbox.snapshot(0, 1).server_restarts, 1u);
  map(1000, taken_at + 0.1, 0xBBBB);
  EXPECT_EQ(new_map(), 1000u) << "its next maps follow";
}

TEST_F(BusInboxTest, AForgedFreshEpochMapIsRefusedWhileTheServerPublishes) {
  // What broke: a forged map with a fresh epoch was taken for a restarted state server.
  uint32_t seq = 1;
  double t = 0;
  for (; t < 2.0; t += 0.1) map(seq++, t);
  new_map();
  map(5000, t, 0xF0F0);  // forged: fresh epoch, any seq
  EXPECT_EQ(new_map(), 0u);
  EXPECT_EQ(rejected("epoch_conflict"), 1u);
  EXPECT_EQ(inbox.snapshot(0, 1).server_restarts, 0u);
  map(seq, t + 0.1);
  EXPECT_EQ(new_map(), seq) << "the real server's maps go on";
  // One that slips in while the server is silent for a moment is undone by its next map.
  map(7000, t + 0.1 + 1.5, 0xF0F0);
  EXPECT_EQ(new_map(), 7000u);
  map(seq + 1, t + 0.1 + 1.6);
  EXPECT_EQ(new_map(), seq + 1) << "the real server reclaims";
  map(7001, t + 0.1 + 1.7, 0xF0F0);
  EXPECT_EQ(new_map(), 0u);
  EXPECT_EQ(rejected("stale_epoch"), 1u);
}

TEST_F(BusInboxTest, ForgedMapSequenceJumpDoesNotFreezeMaps) {
  // What broke: one valid map carrying a huge seq froze every agent's map counter.
  map(5);
  new_map();
  map(5 + 2000000000u);
  EXPECT_EQ(new_map(), 0u);
  EXPECT_EQ(rejected("seq_jump"), 1u);
  map(6);
  EXPECT_EQ(new_map(), 6u);
  // A forged seq a little ahead is taken (it cannot be told from lost maps), but the real
  // server's next maps take over after SeqTracker::kResyncAfter of them.
  map(6 + 999);
  new_map();
  bool real_again = false;
  for (uint32_t seq = 7; seq < 7 + bus::SeqTracker::kResyncAfter; ++seq) {
    map(seq);
    if (new_map() == seq) real_again = true;
  }
  EXPECT_TRUE(real_again);
}

TEST_F(BusInboxTest, RunEventsOfTwoSendersWithTheSameSeqBothCount) {
  event(1, bus::EVENT_START, bus::kNoRobot, 0xAAAA);
  event(1, bus::EVENT_ABORT, bus::kNoRobot, 0xCCCC);  // the tool's seq 1
  EXPECT_TRUE(run().aborted);
  EXPECT_EQ(inbox.snapshot(0, 1).events, 2u);
}

TEST_F(BusInboxTest, TheToolsAbortAfterItsRobotDroppedEventIsNotTakenForARepeat) {
  // The tool publishes every event with seq 0 under its one epoch.
  event(1, bus::EVENT_START, bus::kNoRobot, 0xAAAA);
  event(0, bus::EVENT_ROBOT_DROPPED, 2, 0xCCCC);
  event(0, bus::EVENT_ABORT, bus::kNoRobot, 0xCCCC);
  EXPECT_TRUE(run().aborted);
  EXPECT_EQ(inbox.snapshot(0, 1).events, 3u);
}
