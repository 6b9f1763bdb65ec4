// Queryables and get over a real loopback link: replies carry bytes derived from the query,
// parameters and payload reach the server, error replies are marked, nobody answering is 0.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>

#include "agent_host/bus/bus.hpp"
#include "bus_test_util.hpp"

using namespace agent::bus;
using namespace std::chrono_literals;

namespace {

// Waits until a get on key reaches a queryable (declarations propagate asynchronously).
void wait_served(const Session& s, const std::string& key) {
  ASSERT_TRUE(bus_test::wait_until([&] { return !s.get(key, 500ms).empty(); })) << key;
}

}  // namespace

TEST(BusQuery, GetCollectsReplyBuiltFromQueryPayload) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  std::atomic<int> served{0};
  Queryable q = server.declare_queryable("mas/test/map/current", [&](const Query& query) {
    std::vector<std::uint8_t> reply{'M'};
    const auto in = query.payload().to_vector();
    reply.insert(reply.end(), in.rbegin(), in.rend());
    EXPECT_EQ(query.reply(reply), ZSHIM_OK);
    ++served;
  });
  wait_served(client, "mas/test/map/current");
  const std::vector<std::uint8_t> request{'Q', 1, 0xFF, 0xFF, 2, 0, 0, 0};
  const auto replies = client.get("mas/test/map/current", 2000ms, request);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_FALSE(replies[0].is_error);
  EXPECT_EQ(replies[0].key, "mas/test/map/current");
  EXPECT_EQ(replies[0].payload, (std::vector<std::uint8_t>{'M', 0, 0, 0, 2, 0xFF, 0xFF, 1, 'Q'}));
  EXPECT_GE(served.load(), 2);
}

TEST(BusQuery, ParametersErrorRepliesAndCallbackDelivery) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  Queryable q = server.declare_queryable("mas/test/event/last", [](const Query& query) {
    if (query.parameters() == "fail=1") {
      query.reply_error(std::string_view("no event yet"));
    } else {
      query.reply(std::string_view(query.parameters()));
    }
  });
  wait_served(client, "mas/test/event/last");
  const auto err = client.get("mas/test/event/last?fail=1");
  ASSERT_EQ(err.size(), 1u);
  EXPECT_TRUE(err[0].is_error);
  EXPECT_EQ(std::string(err[0].payload.begin(), err[0].payload.end()), "no event yet");

  std::string seen;
  const int n = client.get(
      "mas/test/event/last?planes=2",
      [&](std::string_view key, Bytes data, bool is_error) {
        EXPECT_FALSE(is_error);
        seen = std::string(key) + "=" + std::string(reinterpret_cast<const char*>(data.data), data.size);
      },
      1000ms);
  EXPECT_EQ(n, 1);
  EXPECT_EQ(seen, "mas/test/event/last=planes=2");
}

TEST(BusQuery, NoQueryableMeansNoRepliesAndNoHang) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(client.get("mas/test/nobody/home", 1500ms).empty());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
}

TEST(BusQuery, ThrowingHandlerIsCountedAndQueryStillEnds) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  Queryable good = server.declare_queryable("mas/test/q/good", [](const Query& q) { q.reply(Bytes()); });
  Queryable bad = server.declare_queryable("mas/test/q/bad", [](const Query&) { throw std::runtime_error("boom"); });
  wait_served(client, "mas/test/q/good");
  EXPECT_TRUE(client.get("mas/test/q/bad", 1000ms).empty());
  EXPECT_EQ(bad.handler_errors(), 1u);
  EXPECT_EQ(client.get("mas/test/q/*", 1000ms).size(), 1u);
}
