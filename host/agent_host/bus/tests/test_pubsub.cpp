// Publish/subscribe between two C++ sessions over a real loopback Zenoh link: every message
// arrives, bytes unchanged, with publishers, one-shot puts and the bus.md QoS presets.
#include <gtest/gtest.h>

#include "agent_host/bus/bus.hpp"
#include "bus_test_util.hpp"

using namespace agent::bus;
using bus_test::Inbox;
using bus_test::pattern;
using bus_test::wait_until;

TEST(BusPubSub, PublisherDeliversEveryMessageIntactToOtherSession) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  Inbox inbox;
  Subscriber sub = server.declare_subscriber("mas/test/obs/*", inbox.handler());
  Publisher pub = client.declare_publisher("mas/test/obs/3", qos::observation());
  ASSERT_TRUE(wait_until([&] { return pub.has_subscribers(); }));
  constexpr int kN = 300;
  for (int i = 0; i < kN; ++i) ASSERT_EQ(pub.put(pattern(i)), ZSHIM_OK) << last_error();
  ASSERT_TRUE(wait_until([&] { return inbox.size() == kN; })) << inbox.size();
  for (int i = 0; i < kN; ++i) {
    EXPECT_EQ(inbox.got[i].first, "mas/test/obs/3");
    EXPECT_EQ(inbox.got[i].second, pattern(i)) << "message " << i;  // reliable + block: in order
  }
  EXPECT_EQ(sub.handler_errors(), 0u);
}

TEST(BusPubSub, OneShotPutAndEmptyPayloadArrive) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep, "peer");
  Inbox inbox;
  Subscriber sub = client.declare_subscriber("mas/test/event", inbox.handler());
  Publisher probe = server.declare_publisher("mas/test/event");
  ASSERT_TRUE(wait_until([&] { return probe.has_subscribers(); }));
  EXPECT_EQ(server.put("mas/test/event", std::string_view("abc"), qos::event()), ZSHIM_OK);
  EXPECT_EQ(server.put("mas/test/event", Bytes()), ZSHIM_OK);
  ASSERT_TRUE(wait_until([&] { return inbox.size() == 2; }));
  EXPECT_EQ(inbox.got[0].second, (std::vector<std::uint8_t>{'a', 'b', 'c'}));
  EXPECT_TRUE(inbox.got[1].second.empty());
}

TEST(BusPubSub, BestEffortPresetsStillDeliverOnLoopback) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  Inbox inbox;
  Subscriber sub = server.declare_subscriber("mas/test/pose/**", inbox.handler());
  Publisher pose = client.declare_publisher("mas/test/pose/1", qos::pose());
  ASSERT_TRUE(wait_until([&] { return pose.has_subscribers(); }));
  for (int i = 0; i < 20; ++i) ASSERT_EQ(pose.put(pattern(i)), ZSHIM_OK);
  // Drop-on-congestion may lose samples under load; on an idle loopback link some must arrive.
  EXPECT_TRUE(wait_until([&] { return inbox.size() >= 1; }));
}

TEST(BusPubSub, SubscriberOnlySeesItsKeys) {
  const auto ep = bus_test::loopback_endpoint();
  Session a = Session::listen_on(ep);
  Session b = Session::connect_to(ep);
  Inbox inbox;
  Subscriber sub = a.declare_subscriber("mas/test/map", inbox.handler());
  Publisher other = b.declare_publisher("mas/test/mapx");
  Publisher mine = b.declare_publisher("mas/test/map");
  ASSERT_TRUE(wait_until([&] { return mine.has_subscribers(); }));
  EXPECT_FALSE(other.has_subscribers());
  other.put(std::string_view("no"));
  mine.put(std::string_view("yes"));
  ASSERT_TRUE(wait_until([&] { return inbox.size() >= 1; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(inbox.size(), 1u);
  EXPECT_EQ(inbox.got[0].first, "mas/test/map");
}
