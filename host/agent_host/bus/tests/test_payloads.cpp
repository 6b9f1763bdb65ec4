// Payload edge cases over real sessions: the largest map bus.md allows, and callbacks that
// publish on their own session (local delivery re-enters the shim on the same thread).
#include <gtest/gtest.h>

#include "agent_host/bus/bus.hpp"
#include "bus_test_util.hpp"

using namespace agent::bus;
using bus_test::Inbox;
using bus_test::pattern;
using bus_test::wait_until;

TEST(BusPayloads, LargestMapPayloadArrivesIntact) {
  // bus.md's biggest payload: a raw 2048 x 2048 map with both planes (48 + 8 MiB bytes).
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  Inbox inbox;
  Subscriber sub = client.declare_subscriber("mas/test/map", inbox.handler());
  Publisher pub = server.declare_publisher("mas/test/map", qos::map());
  ASSERT_TRUE(wait_until([&] { return pub.has_subscribers(); }));
  std::vector<std::uint8_t> big(48 + 2 * 2048 * 2048);
  for (size_t k = 0; k < big.size(); ++k) big[k] = static_cast<std::uint8_t>(k * 2654435761u >> 24);
  ASSERT_EQ(pub.put(big), ZSHIM_OK) << last_error();
  // 56 MiB in Zenoh fragments: seconds on a loaded 2-core machine; a lost payload never comes.
  ASSERT_TRUE(wait_until([&] { return inbox.size() == 1; }, std::chrono::seconds(60)));
  EXPECT_TRUE(inbox.got[0].second == big);
}

TEST(BusPayloads, CallbackMayPublishOnItsOwnSession) {
  // Local delivery runs the next callback on the same thread: the shim must be reentrant.
  const auto ep = bus_test::loopback_endpoint();
  Session s = Session::listen_on(ep);
  Inbox inbox;
  Subscriber relay = s.declare_subscriber("mas/test/in", [&s](const Sample& m) {
    EXPECT_EQ(s.put("mas/test/out", m.payload), ZSHIM_OK);
  });
  Subscriber out = s.declare_subscriber("mas/test/out", inbox.handler());
  for (int i = 0; i < 10; ++i) ASSERT_EQ(s.put("mas/test/in", pattern(i)), ZSHIM_OK);
  ASSERT_TRUE(wait_until([&] { return inbox.size() == 10; }));
  EXPECT_EQ(inbox.got[9].second, pattern(9));
  EXPECT_EQ(relay.handler_errors(), 0u);
}
