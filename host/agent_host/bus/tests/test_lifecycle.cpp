// Destruction while messages flow: undeclaring waits for callbacks in flight, so state the
// callback captured can be freed right after; moves keep the callback alive; closing the
// session first leaves entities safe to destroy.
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "agent_host/bus/bus.hpp"
#include "bus_test_util.hpp"

using namespace agent::bus;
using namespace std::chrono_literals;

namespace {

// Publishes on key from its own thread until stopped.
struct Pump {
  std::atomic<bool> run{true};
  std::atomic<int> sent{0};
  std::thread t;
  Pump(Publisher& p) : t([this, &p] {
    std::vector<std::uint8_t> data(64, 0xA5);
    while (run) {
      if (p.put(data) == ZSHIM_OK) ++sent;
      std::this_thread::sleep_for(200us);
    }
  }) {}
  ~Pump() {
    run = false;
    t.join();
  }
};

// Callback state that records whether it was touched after being declared dead.
struct Probe {
  std::atomic<bool> alive{true};
  std::atomic<int> calls{0};
  std::atomic<int> after_death{0};
};

}  // namespace

TEST(BusLifecycle, DestroyingSubscriberWhileMessagesFlowWaitsForCallbacks) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  Publisher pub = client.declare_publisher("mas/test/flow", qos::telemetry());
  Pump pump(pub);
  for (int round = 0; round < 5; ++round) {
    auto probe = std::make_shared<Probe>();
    auto sub = std::make_unique<Subscriber>(server.declare_subscriber("mas/test/flow", [probe](const Sample&) {
      if (!probe->alive) ++probe->after_death;
      ++probe->calls;
      std::this_thread::sleep_for(2ms);  // keep a callback in flight at destruction time
      if (!probe->alive) ++probe->after_death;
    }));
    ASSERT_TRUE(bus_test::wait_until([&] { return probe->calls > 3; }));
    sub.reset();  // must block until the running callback has returned
    probe->alive = false;
    std::this_thread::sleep_for(20ms);
    EXPECT_EQ(probe->after_death, 0) << "callback ran after its subscriber was destroyed";
  }
  EXPECT_GT(pump.sent, 0);
}

TEST(BusLifecycle, MovedSubscriberKeepsReceiving) {
  const auto ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
  std::atomic<int> calls{0};
  Subscriber outer;
  {
    Subscriber inner = server.declare_subscriber("mas/test/move", [&](const Sample&) { ++calls; });
    outer = std::move(inner);
  }
  EXPECT_TRUE(outer.valid());
  Publisher pub = client.declare_publisher("mas/test/move");
  ASSERT_TRUE(bus_test::wait_until([&] { return pub.has_subscribers(); }));
  pub.put(std::string_view("x"));
  EXPECT_TRUE(bus_test::wait_until([&] { return calls == 1; }));
}

TEST(BusLifecycle, SessionClosedBeforeItsEntitiesWhileMessagesFlow) {
  const auto ep = bus_test::loopback_endpoint();
  auto server = std::make_unique<Session>(Session::listen_on(ep));
  Session client = Session::connect_to(ep, "peer");
  Publisher pub = client.declare_publisher("mas/test/close");
  Pump pump(pub);
  std::atomic<int> calls{0};
  Subscriber sub = server->declare_subscriber("mas/test/close", [&](const Sample&) { ++calls; });
  Queryable q = server->declare_queryable("mas/test/close/q", [](const Query& query) { query.reply(Bytes()); });
  ASSERT_TRUE(bus_test::wait_until([&] { return calls > 3; }));
  server.reset();  // closes: no callback may run after this returns
  const int frozen = calls;
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(calls, frozen);
  sub.reset();  // destroying inert entities of a closed session is safe
  q.reset();
}
