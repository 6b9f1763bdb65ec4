// The C++ side of tests/interop/test_zenoh_cpp_python.py: publishes, subscribes, serves and
// queries real bus payloads (mas::bus codec) over agent::bus, printing one line per event on
// stdout so the Python test can compare bytes and decoded fields.
//
//   zenoh_interop_peer (--connect EP | --listen EP | --config FILE) [--mode M] COMMAND ARGS
//     pub KEY COUNT pose|obs|pattern ROBOT   wait for a subscriber, publish COUNT payloads
//     sub KEY COUNT TIMEOUT_MS               print "ready", then "sample KEY HEX SUMMARY" lines
//     serve KEY COUNT                        print "ready", answer COUNT queries with a map
//     get SELECTOR HEX TIMEOUT_MS            print "reply KEY HEX SUMMARY" lines, "replies N"
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "agent_host/bus/bus.hpp"
#include "mas_protocol/bus.hpp"

namespace ab = agent::bus;
namespace mb = mas::bus;
using namespace std::chrono_literals;

namespace {

std::string hex(ab::Bytes b) {
  static const char* d = "0123456789abcdef";
  std::string s;
  s.reserve(b.size * 2);
  for (std::size_t i = 0; i < b.size; ++i) {
    s += d[b.data[i] >> 4];
    s += d[b.data[i] & 15];
  }
  return s.empty() ? "-" : s;
}

std::vector<std::uint8_t> unhex(const std::string& s) {
  std::vector<std::uint8_t> out;
  if (s == "-") return out;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2) out.push_back(static_cast<std::uint8_t>(std::stoi(s.substr(i, 2), nullptr, 16)));
  return out;
}

// The sender epoch of this peer's messages: fixed, so the Python test can build the same bytes.
constexpr std::uint32_t kInteropEpoch = 0x1E7E0001u;

// The i-th test message of each format; the Python test builds the same values independently.
std::vector<std::uint8_t> make_payload(const std::string& format, int i, std::uint16_t robot) {
  if (format == "pose") {
    mb::Pose p;
    p.epoch = kInteropEpoch;
    p.robot_id = robot;
    p.seq = static_cast<std::uint32_t>(i);
    p.source_time = 1000.0 + i * 0.01;
    p.stamp = 1.7e9 + i * 0.01;
    p.x = static_cast<float>(10.0 + i * 0.5);
    p.z = static_cast<float>(20.0 + i * 0.25);
    p.heading = static_cast<float>(-3.0 + i * 0.01);
    p.tracking_valid = i % 5 != 0;
    return mb::encode(p);
  }
  if (format == "obs") {
    mb::Observation o;
    o.epoch = kInteropEpoch;
    o.robot_id = robot;
    o.seq = static_cast<std::uint32_t>(i);
    o.stamp = 1.7e9 + i * 0.1;
    for (int k = 0; k < i % 4; ++k) {
      const std::uint8_t sensor = static_cast<std::uint8_t>(1 + k % 3);
      o.entries.push_back({sensor, static_cast<std::uint8_t>(sensor == 1 ? (i + k) % 8 : 0),
                           static_cast<float>(5.0 + i + k * 0.5), static_cast<float>(100.0 - i - k * 0.25)});
    }
    return mb::encode(o);
  }
  std::vector<std::uint8_t> v(static_cast<std::size_t>(1 + (i * 37) % 700));
  for (std::size_t k = 0; k < v.size(); ++k) v[k] = static_cast<std::uint8_t>(i * 31 + k * 7);
  return v;
}

// What the C++ codec made of a payload: "ok KIND fields..." or "reject REASON".
std::string summary(ab::Bytes b) {
  const mb::DecodeResult r = mb::decode(b.data, b.size);
  if (!r.ok()) return std::string("reject ") + mb::reason_name(r.reason);
  char buf[256];
  if (const auto* p = std::get_if<mb::Pose>(&r.message)) {
    std::snprintf(buf, sizeof buf, "ok P %u %u %.17g %.17g %.9g %.9g %.9g %d", p->robot_id, p->seq, p->source_time,
                  p->stamp, p->x, p->z, p->heading, p->tracking_valid ? 1 : 0);
  } else if (const auto* o = std::get_if<mb::Observation>(&r.message)) {
    std::snprintf(buf, sizeof buf, "ok O %u %u %.17g %zu", o->robot_id, o->seq, o->stamp, o->entries.size());
  } else if (const auto* m = std::get_if<mb::MapMsg>(&r.message)) {
    long occ = 0, vis = 0;
    for (auto q : m->occupancy) occ += q;
    if (m->visits)
      for (auto q : *m->visits) vis += q;
    std::snprintf(buf, sizeof buf, "ok M %u %u %u %.9g %u %.9g %u %ld %ld", m->seq, m->rows, m->cols, m->cell_size,
                  m->coverage_count, m->explored_fraction, m->planes(), occ, m->visits ? vis : -1L);
  } else {
    std::snprintf(buf, sizeof buf, "ok other");
  }
  return buf;
}

// The map this peer serves: rows x cols, cell (i, j) = (i * 13 + j * 7 + seq) % 255.
std::vector<std::uint8_t> make_map(std::uint32_t seq, bool visits) {
  mb::MapMsg m;
  m.epoch = kInteropEpoch;
  m.seq = seq;
  m.stamp = 1.7e9 + seq;
  m.rows = 12;
  m.cols = 24;
  m.cell_size = 10.0f;
  m.coverage_count = static_cast<std::uint16_t>(3 + seq);
  m.explored_fraction = 0.25f;
  m.step = 40 + seq;
  m.occupancy.resize(std::size_t(m.rows) * m.cols);
  for (std::size_t k = 0; k < m.occupancy.size(); ++k)
    m.occupancy[k] = static_cast<std::uint8_t>(((k / m.cols) * 13 + (k % m.cols) * 7 + seq) % 255);
  if (visits) m.visits = std::vector<std::uint8_t>(m.occupancy.size(), 2);
  return mb::encode(m);
}

void say(const std::string& line) {
  std::fputs((line + "\n").c_str(), stdout);
  std::fflush(stdout);
}

int usage() {
  std::fputs("usage: zenoh_interop_peer (--connect EP | --listen EP | --config FILE) [--mode M] pub|sub|serve|get ...\n", stderr);
  return 2;
}

int run(int argc, char** argv) {
  ab::SessionOptions opt;
  int i = 1;
  for (; i + 1 < argc && argv[i][0] == '-'; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--connect") opt.connect.push_back(argv[i + 1]);
    else if (flag == "--listen") opt.listen.push_back(argv[i + 1]);
    else if (flag == "--mode") opt.mode = argv[i + 1];
    else if (flag == "--config") opt.config_file = argv[i + 1];
    else return usage();
  }
  if (opt.mode.empty() && opt.config_file.empty()) opt.mode = opt.listen.empty() ? "client" : "peer";
  const std::vector<std::string> a(argv + i, argv + argc);
  if (a.size() < 3) return usage();
  ab::Session session(opt);
  const std::string& cmd = a[0];
  if (cmd == "pub" && a.size() == 5) {
    const int count = std::stoi(a[2]);
    // Reliable + block for every format: the test checks that all COUNT messages arrive, which
    // the drop-on-congestion pose QoS does not promise.
    ab::Publisher pub = session.declare_publisher(a[1], ab::qos::observation());
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (!pub.has_subscribers()) {
      if (std::chrono::steady_clock::now() > deadline) return say("error no subscriber"), 1;
      std::this_thread::sleep_for(10ms);
    }
    for (int k = 0; k < count; ++k)
      if (pub.put(make_payload(a[3], k, static_cast<std::uint16_t>(std::stoi(a[4])))) != ZSHIM_OK)
        return say("error " + ab::last_error()), 1;
    say("sent " + std::to_string(count));
    std::this_thread::sleep_for(300ms);  // let the reliable queue drain before closing
    return 0;
  }
  if (cmd == "sub" && a.size() == 4) {
    const int count = std::stoi(a[2]);
    std::mutex m;
    std::condition_variable cv;
    int got = 0;
    ab::Subscriber sub = session.declare_subscriber(a[1], [&](const ab::Sample& s) {
      std::lock_guard<std::mutex> lock(m);
      say("sample " + std::string(s.key) + " " + hex(s.payload) + " " + summary(s.payload));
      ++got;
      cv.notify_all();
    });
    say("ready");
    std::unique_lock<std::mutex> lock(m);
    const bool all = cv.wait_for(lock, std::chrono::milliseconds(std::stoi(a[3])), [&] { return got >= count; });
    return all ? 0 : 1;
  }
  if (cmd == "serve" && a.size() == 3) {
    const int count = std::stoi(a[2]);
    std::atomic<int> served{0};
    ab::Queryable q = session.declare_queryable(a[1], [&](const ab::Query& query) {
      const auto req = mb::decode_as<mb::MapRequest>(query.payload().data, query.payload().size);
      const bool visits = query.payload().size == 0 || (req.ok() && (req.value.planes & mb::PLANE_VISITS));
      say("query " + std::string(query.key()) + " " + hex(query.payload()) + " " + summary(query.payload()));
      if (query.payload().size != 0 && !req.ok()) {
        query.reply_error(std::string_view(mb::reason_name(req.reason)));
      } else {
        query.reply(make_map(static_cast<std::uint32_t>(served.load()), visits));
      }
      ++served;
    });
    say("ready");
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (served < count && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(5ms);
    std::this_thread::sleep_for(200ms);  // the last reply is still on its way
    return served >= count ? 0 : 1;
  }
  if (cmd == "get" && a.size() == 4) {
    const int n = session.get(
        a[1],
        [](std::string_view key, ab::Bytes data, bool is_error) {
          say((is_error ? "error_reply " : "reply ") + std::string(key.empty() ? "-" : key) + " " + hex(data) + " " +
              (is_error ? std::string(reinterpret_cast<const char*>(data.data), data.size) : summary(data)));
        },
        std::chrono::milliseconds(std::stoi(a[3])), unhex(a[2]));
    say("replies " + std::to_string(n));
    return 0;
  }
  return usage();
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    say(std::string("error ") + e.what());
    return 1;
  }
}
