// Every clock.vec vector through the C++ codec: decode, check fields, re-encode to the same
// bytes; every malformed one rejected with its reason.
#include <gtest/gtest.h>

#include <cmath>

#include "mas_protocol/clock.hpp"
#include "mas_protocol/vectors.hpp"

namespace clk = mas::clock;
namespace bus = mas::bus;
using mas::vectors::Vector;

namespace {

template <class T>
void check_fields(const Vector& v, const T& m) {
  if (v.has("robot_id")) {
    EXPECT_EQ(m.robot_id, v.as_int("robot_id")) << v.where();
  }
  if (v.has("seq")) {
    EXPECT_EQ(m.seq, v.as_int("seq")) << v.where();
  }
  if (v.has("t1")) {
    EXPECT_EQ(m.t1, v.as_float("t1")) << v.where();
  }
}

template <class T>
void check(const Vector& v, const bus::Decoded<T>& d) {
  if (v.reject()) {
    ASSERT_FALSE(d.ok()) << v.where() << ": accepted, want " << *v.reject();
    EXPECT_EQ(bus::reason_name(d.reason), *v.reject()) << v.where() << ": " << d.detail;
    return;
  }
  ASSERT_TRUE(d.ok()) << v.where() << ": " << d.detail;
  check_fields(v, d.value);
  EXPECT_EQ(clk::encode(d.value), v.bytes) << v.where() << ": re-encoded bytes differ";
}

}  // namespace

TEST(ClockVectors, EveryVectorDecodesChecksAndReencodesOrIsRejected) {
  int good = 0, bad = 0;
  for (const Vector& v : mas::vectors::load_named("clock.vec")) {
    if (v.message == "clock.request") {
      check(v, clk::decode_request(v.bytes.data(), v.bytes.size()));
    } else if (v.message == "clock.reply") {
      auto d = clk::decode_reply(v.bytes.data(), v.bytes.size());
      check(v, d);
      if (d.ok()) {
        EXPECT_EQ(d.value.t2, v.as_float("t2")) << v.where();
        EXPECT_EQ(d.value.t3, v.as_float("t3")) << v.where();
      }
    } else {
      ADD_FAILURE() << v.where() << ": unknown message type " << v.message;
    }
    (v.reject() ? bad : good)++;
  }
  EXPECT_GE(good, 4);
  EXPECT_GE(bad, 10);
}

TEST(ClockVectors, EncodersRefuseWhatDecodersReject) {
  EXPECT_THROW(clk::encode(clk::Request{1, 2, std::nan("")}), std::invalid_argument);
  EXPECT_THROW(clk::encode(clk::Reply{1, 2, 0.0, 3.0, 2.0}), std::invalid_argument);
  EXPECT_EQ(clk::key_clock("mas"), "mas/clock/server/0");
}
