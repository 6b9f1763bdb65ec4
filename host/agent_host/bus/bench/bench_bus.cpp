// Figures for the bus binding over a real loopback Zenoh link between two sessions (client ->
// listening peer, as on one machine): publish rate, pub/sub round trip, get round trip with a
// thesis-size map reply. Prints google-benchmark tables; not a test.
#include <benchmark/benchmark.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <vector>

#include "agent_host/bus/bus.hpp"
#include "../tests/bus_test_util.hpp"

using namespace agent::bus;

namespace {

struct Link {
  std::string ep = bus_test::loopback_endpoint();
  Session server = Session::listen_on(ep);
  Session client = Session::connect_to(ep);
};

Link& link() {
  static Link l;
  return l;
}

// Telemetry-sized (64 B) puts on a reliable publisher with a remote subscriber counting them.
void BM_PublishTelemetry(benchmark::State& state) {
  std::atomic<std::int64_t> received{0};
  Subscriber sub = link().server.declare_subscriber("bench/telemetry/1", [&](const Sample&) { ++received; });
  Publisher pub = link().client.declare_publisher("bench/telemetry/1", qos::observation());
  bus_test::wait_until([&] { return pub.has_subscribers(); });
  const std::vector<std::uint8_t> payload(64, 0x5A);
  for (auto _ : state) benchmark::DoNotOptimize(pub.put(payload));
  bus_test::wait_until([&] { return received >= static_cast<std::int64_t>(state.iterations()); });
  state.SetItemsProcessed(state.iterations());
  state.counters["delivered"] = static_cast<double>(received.load()) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PublishTelemetry)->UseRealTime();

// Pose-sized (40 B) ping from client to server and pong back: one iteration = one round trip.
void BM_PubSubRoundTrip(benchmark::State& state) {
  std::mutex m;
  std::condition_variable cv;
  std::uint64_t pongs = 0;
  Publisher pong = link().server.declare_publisher("bench/pong", qos::pose());
  Subscriber echo = link().server.declare_subscriber("bench/ping", [&](const Sample& s) { pong.put(s.payload); });
  Subscriber back = link().client.declare_subscriber("bench/pong", [&](const Sample&) {
    std::lock_guard<std::mutex> lock(m);
    ++pongs;
    cv.notify_one();
  });
  Publisher ping = link().client.declare_publisher("bench/ping", qos::pose());
  bus_test::wait_until([&] { return ping.has_subscribers() && pong.has_subscribers(); });
  const std::vector<std::uint8_t> payload(40, 0x11);
  for (auto _ : state) {
    std::unique_lock<std::mutex> lock(m);
    const std::uint64_t want = pongs + 1;
    ping.put(payload);
    if (!cv.wait_for(lock, std::chrono::seconds(1), [&] { return pongs >= want; })) {
      state.SkipWithError("pong lost");
      break;
    }
  }
}
BENCHMARK(BM_PubSubRoundTrip)->UseRealTime();

// get on a queryable answering with a raw 120 x 240 map (28,848 bytes, the thesis arena).
void BM_GetMap(benchmark::State& state) {
  const std::vector<std::uint8_t> map(48 + 120 * 240, 127);
  Queryable q = link().server.declare_queryable("bench/map/current", [&](const Query& query) { query.reply(map); });
  bus_test::wait_until([&] { return !link().client.get("bench/map/current", std::chrono::milliseconds(500)).empty(); });
  std::size_t bytes = 0;
  for (auto _ : state) {
    const auto replies = link().client.get("bench/map/current", std::chrono::milliseconds(1000));
    if (replies.size() != 1) {
      state.SkipWithError("no reply");
      break;
    }
    bytes += replies[0].payload.size();
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
}
BENCHMARK(BM_GetMap)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
