// Every bus.vec vector through the C++ codec: decode, check fields, re-encode to the same
// bytes; every malformed one rejected with its reason; an altered vector must fail.
#include <gtest/gtest.h>

#include <set>

#include "mas_protocol/bus.hpp"
#include "mas_protocol/vectors.hpp"
#include "test_bus_fields.hpp"

using mas::vectors::Vector;
namespace bus = mas::bus;

namespace {

const std::vector<Vector>& all() {
  static const std::vector<Vector> v = mas::vectors::load_named("bus.vec");
  return v;
}

// What the vector test checks, as a list of failures (empty = passes).
std::vector<std::string> check(const Vector& v) {
  char kind = bus::kind_of_name(v.message);
  if (kind == 0) return {"unknown message type " + v.message};
  bus::DecodeResult r = bus::decode(v.bytes, kind);
  if (v.reject()) {
    if (r.ok()) return {"accepted, want reject=" + *v.reject()};
    if (*v.reject() != bus::reason_name(r.reason))
      return {std::string("rejected with ") + bus::reason_name(r.reason) + " (" + r.detail +
              "), want " + *v.reject()};
    return {};
  }
  if (!r.ok()) return {std::string("rejected: ") + bus::reason_name(r.reason) + ": " + r.detail};
  std::vector<std::string> bad = bus::testing::mismatches(v, r.message);
  if (bus::encode(r.message) != v.bytes) bad.push_back("re-encoded bytes differ");
  return bad;
}

std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

}  // namespace

TEST(BusVectors, FileCoversEveryPayloadKindWithGoodAndMalformedVectors) {
  std::set<std::string> good, bad;
  for (const Vector& v : all()) (v.reject() ? bad : good).insert(v.message);
  std::set<std::string> kinds = {"bus.pose", "bus.map", "bus.map_request", "bus.obs",
                                 "bus.telemetry", "bus.heartbeat", "bus.event", "bus.tracking",
                                 "bus.obs_ack"};
  EXPECT_EQ(good, kinds);
  EXPECT_EQ(bad, kinds);
}

TEST(BusVectors, EveryVectorDecodesChecksAndReencodesOrIsRejected) {
  int good = 0, rejected = 0;
  for (const Vector& v : all()) {
    EXPECT_EQ(join(check(v)), "") << v.where();
    (v.reject() ? rejected : good)++;
  }
  EXPECT_GE(good, 20);
  EXPECT_GE(rejected, 60);
}

TEST(BusVectors, AlteredVectorsFailTheComparison) {
  const Vector* pose = nullptr;
  const Vector* event = nullptr;
  for (const Vector& v : all()) {
    if (v.name == "pose_basic") pose = &v;
    if (v.name == "event_complete") event = &v;
  }
  ASSERT_TRUE(pose && event);
  ASSERT_TRUE(check(*pose).empty());

  Vector flipped = *pose;
  flipped.bytes[28] ^= 1;  // low mantissa bit of x
  auto f = check(flipped);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].rfind("x: want", 0), 0u) << f[0];

  Vector wrong = *pose;
  wrong.fields["seq"] = std::int64_t{8};
  EXPECT_EQ(check(wrong), std::vector<std::string>{"seq: want 8, got 7"});

  Vector reserved = *pose;
  reserved.bytes.back() = 1;  // reserved byte: ignored on decode, so re-encoding differs
  EXPECT_EQ(check(reserved), std::vector<std::string>{"re-encoded bytes differ"});

  Vector renamed = *event;
  renamed.fields["reason"] = std::string("x");
  EXPECT_EQ(check(renamed).size(), 1u);

  Vector accepted = *pose;
  accepted.fields["reject"] = std::string("bad_size");
  EXPECT_EQ(check(accepted).size(), 1u);
}
