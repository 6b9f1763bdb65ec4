// Edge cases of the C++ bus codec beyond the vectors: hand-computed bytes, encode-side
// validation, quantising, foreign zlib streams, typed decode, keys, random garbage.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <random>

#include "mas_protocol/bus.hpp"

namespace bus = mas::bus;
using Bytes = std::vector<std::uint8_t>;

TEST(BusEdges, PoseEncodesToHandComputedBytes) {
  bus::Pose p{3, 7, 1024.5, 1700000000.25, 60.5f, 120.25f, static_cast<float>(M_PI / 2), true,
              0x12345678};
  const Bytes want = {
      0x50, 0x02, 0x03, 0x00,                          // 'P', 2, robot 3
      0x78, 0x56, 0x34, 0x12,                          // epoch 0x12345678
      0x07, 0x00, 0x00, 0x00,                          // seq 7
      0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0x90, 0x40,  // 1024.5 = 0x4090020000000000
      0x00, 0x00, 0x10, 0x40, 0xfc, 0x54, 0xd9, 0x41,  // 1700000000.25 = 0x41D954FC40100000
      0x00, 0x00, 0x72, 0x42,                          // 60.5f = 0x42720000
      0x00, 0x80, 0xf0, 0x42,                          // 120.25f = 0x42F08000
      0xdb, 0x0f, 0xc9, 0x3f,                          // (float)pi/2 = 0x3FC90FDB
      0x01, 0x00, 0x00, 0x00};                         // tracking_valid, reserved
  EXPECT_EQ(bus::encode(p), want);
  auto back = bus::decode_as<bus::Pose>(want);
  ASSERT_TRUE(back.ok()) << back.detail;
  EXPECT_EQ(back.value.seq, 7u);
  EXPECT_EQ(back.value.epoch, 0x12345678u);
  EXPECT_EQ(back.value.stamp, 1700000000.25);
  EXPECT_TRUE(back.value.tracking_valid);
}

TEST(BusEdges, EncoderRefusesWhatDecodersWouldReject) {
  EXPECT_THROW(bus::encode(bus::Pose{bus::kNoRobot}), std::invalid_argument);
  bus::Pose nan_pose{1};
  nan_pose.x = NAN;
  EXPECT_THROW(bus::encode(nan_pose), std::invalid_argument);
  bus::Event ev;
  ev.reason = std::string(256, 'a');
  EXPECT_THROW(bus::encode(ev), std::invalid_argument);
  ev.reason = "\xff";
  EXPECT_THROW(bus::encode(ev), std::invalid_argument);
  bus::Observation obs{1, 0, 0.0, std::vector<bus::ObsEntry>(257)};
  EXPECT_THROW(bus::encode(obs), std::invalid_argument);
  obs.entries = {bus::ObsEntry{bus::SENSOR_CAMERA, 1, 0, 0}};
  EXPECT_THROW(bus::encode(obs), std::invalid_argument);
  bus::MapMsg m;
  m.rows = 2;
  m.cols = 2;
  m.occupancy = {0, 1, 2};
  EXPECT_THROW(bus::encode(m), std::invalid_argument);
  m.occupancy = {0, 1, 2, 255};
  EXPECT_THROW(bus::encode(m), std::invalid_argument);
  bus::Heartbeat hb;
  hb.role = 0;
  EXPECT_THROW(bus::encode(hb), std::invalid_argument);
}

TEST(BusEdges, QuantiseRoundsHalfAwayClipsAndInverts) {
  EXPECT_EQ(bus::quantise(0.0f), 0);
  EXPECT_EQ(bus::quantise(0.5f), 127);
  EXPECT_EQ(bus::quantise(1.0f), 254);
  EXPECT_EQ(bus::quantise(-0.3f), 0);
  EXPECT_EQ(bus::quantise(7.0f), 254);
  EXPECT_EQ(bus::quantise(NAN), 127);
  for (int q = 0; q <= 254; ++q) EXPECT_EQ(bus::quantise(bus::dequantise(q)), q);
}

TEST(BusEdges, MapDecodesAForeignZlibStreamAndBothPlanes) {
  bus::MapMsg m;
  m.rows = 3;
  m.cols = 5;
  for (int k = 0; k < 15; ++k) m.occupancy.push_back(static_cast<std::uint8_t>(k * 16));
  m.visits = Bytes(15, 9);
  Bytes ours = bus::encode(m);
  Bytes planes(m.occupancy);
  planes.insert(planes.end(), m.visits->begin(), m.visits->end());
  Bytes z(compressBound(planes.size()));
  uLongf zlen = z.size();
  ASSERT_EQ(compress2(z.data(), &zlen, planes.data(), planes.size(), 9), Z_OK);
  Bytes foreign(ours.begin(), ours.begin() + 48);
  for (int k = 0; k < 4; ++k) foreign.push_back(static_cast<std::uint8_t>(zlen >> (8 * k)));
  foreign.insert(foreign.end(), z.begin(), z.begin() + zlen);
  for (const Bytes& b : {ours, foreign}) {
    auto r = bus::decode_as<bus::MapMsg>(b);
    ASSERT_TRUE(r.ok()) << r.detail;
    EXPECT_EQ(r.value.occupancy, m.occupancy);
    EXPECT_EQ(r.value.visits, m.visits);
    EXPECT_EQ(r.value.planes(), 3);
  }
}

TEST(BusEdges, TypedDecodeOfTheWrongKindIsBadKind) {
  Bytes hb = bus::encode(bus::Heartbeat{});
  auto r = bus::decode_as<bus::Pose>(hb);
  EXPECT_EQ(r.reason, bus::Reason::bad_kind);
  EXPECT_TRUE(bus::decode(hb).ok());
  EXPECT_EQ(bus::kind_of_name("bus.tracking"), 'S');
  EXPECT_EQ(bus::kind_of_name("posture"), 0);
}

TEST(BusEdges, KeyHelpers) {
  EXPECT_EQ(bus::key_pose("mas", 3), "mas/pose/3");
  EXPECT_EQ(bus::key_pose("lab/run7/", "*"), "lab/run7/pose/*");
  EXPECT_EQ(bus::key_map("mas"), "mas/map");
  EXPECT_EQ(bus::key_map_current("mas"), "mas/map/current");
  EXPECT_EQ(bus::key_obs("mas", 2), "mas/obs/2");
  EXPECT_EQ(bus::key_telemetry("mas", 2), "mas/telemetry/2");
  EXPECT_EQ(bus::key_heartbeat("mas", "agent", 4), "mas/heartbeat/agent/4");
  EXPECT_EQ(bus::key_event("mas"), "mas/event");
  EXPECT_EQ(bus::key_event_last("mas"), "mas/event/last");
  EXPECT_EQ(bus::key_event_agent("mas", 3), "mas/event/agent/3");
  EXPECT_EQ(bus::key_event_agent("lab/run7/", "*"), "lab/run7/event/agent/*");
  EXPECT_EQ(bus::key_tracking("mas", 5), "mas/tracking/5");
  EXPECT_EQ(bus::key_obs_ack("mas", 3), "mas/ack/obs/3");
  EXPECT_THROW(bus::key_heartbeat("mas", "robot", 1), std::invalid_argument);
  EXPECT_THROW(bus::key_map(""), std::invalid_argument);
}

TEST(BusEdges, RandomGarbageIsRejectedWithAReasonNeverACrash) {
  bus::MapMsg map;
  map.rows = map.cols = 4;
  map.occupancy = Bytes(16, 127);
  std::vector<Bytes> seeds = {
      bus::encode(bus::Pose{1, 2, 3, 4, 5, 6, 0.5f, true}), bus::encode(map),
      bus::encode(bus::Observation{1, 2, 3, {bus::ObsEntry{1, 2, 3, 4}}}),
      bus::encode(bus::Event{1, 2, 3, 4, 0.5f, 3, "why"}), bus::encode(bus::MapRequest{}),
      bus::encode(bus::Telemetry{1}), bus::encode(bus::Heartbeat{}),
      bus::encode(bus::TrackingStatus{1}), bus::encode(bus::ObsAck{1})};
  std::mt19937 rng(2);
  int ok = 0, rejected = 0;
  for (int n = 0; n < 3000; ++n) {
    Bytes b = seeds[rng() % seeds.size()];
    for (int k = 1 + rng() % 4; k > 0; --k) {
      int op = rng() % 3;
      if (op == 0 && !b.empty()) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
      else if (op == 1 && !b.empty()) b.resize(rng() % b.size());
      else for (int j = 1 + rng() % 13; j > 0; --j) b.push_back(static_cast<std::uint8_t>(rng()));
    }
    auto r = bus::decode(b);
    if (r.ok()) ++ok; else { ++rejected; EXPECT_NE(r.detail, ""); }
  }
  EXPECT_GT(ok, 0);
  EXPECT_GT(rejected, 0);
}

TEST(BusEdges, EveryMessageCarriesTheProcessEpochUnlessItSetsOne) {
  EXPECT_NE(bus::process_epoch(), 0u);
  EXPECT_EQ(bus::process_epoch(), bus::process_epoch());
  EXPECT_EQ(bus::Heartbeat{}.epoch, bus::process_epoch());
  bus::Observation o{1, 2, 3.0, {}};
  o.epoch = 0xA1B2C3D4u;
  Bytes b = bus::encode(o);
  ASSERT_EQ(b.size(), 20u);
  EXPECT_EQ(b[1], 2);
  EXPECT_EQ((Bytes{b.begin() + 4, b.begin() + 8}), (Bytes{0xd4, 0xc3, 0xb2, 0xa1}));
  auto r = bus::decode_as<bus::Observation>(b);
  ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_EQ(r.value.epoch, 0xA1B2C3D4u);
  EXPECT_NE(bus::new_epoch(), bus::new_epoch());  // 1 in 2^32 to fail
}

TEST(BusEdges, OldVersion1PayloadIsRejectedWithAClearReason) {
  const Bytes v1 = {'O', 1, 5, 0, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};  // layout 1: no epoch
  auto r = bus::decode_as<bus::Observation>(v1);
  EXPECT_EQ(r.reason, bus::Reason::bad_version);
  EXPECT_NE(r.detail.find("version 1"), std::string::npos) << r.detail;
  EXPECT_NE(r.detail.find("epoch"), std::string::npos) << r.detail;
}

TEST(BusEdges, AnAckCoversTheSeqsBeforeNextAndTheBitsOfItsWindowOfItsEpochOnly) {
  bus::ObsAck a{3};
  a.obs_epoch = 7;
  a.next_seq = 68;
  a.acked[0] = 0x09;   // 69 and 72
  a.acked[31] = 0x80;  // 68 + 1 + 255
  EXPECT_TRUE(a.covers(7, 67));
  EXPECT_TRUE(a.covers(7, 0));
  EXPECT_FALSE(a.covers(7, 68));   // the oldest hole
  EXPECT_TRUE(a.covers(7, 69));
  EXPECT_FALSE(a.covers(7, 70));
  EXPECT_TRUE(a.covers(7, 72));
  EXPECT_TRUE(a.covers(7, 68 + 256));
  EXPECT_FALSE(a.covers(7, 68 + 257));
  EXPECT_FALSE(a.covers(8, 67));   // another epoch
  a.next_seq = 2;                  // wraps: 0xFFFFFFFF is behind 2
  EXPECT_TRUE(a.covers(7, 0xFFFFFFFFu));
}
