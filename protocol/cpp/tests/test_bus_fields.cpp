// Field view of decoded bus messages for the vector tests (see test_bus_fields.hpp).
#include "test_bus_fields.hpp"

#include <numeric>
#include <sstream>
#include <variant>

namespace mas::bus::testing {
namespace {

using Fields = std::map<std::string, Got>;

Got i(std::int64_t v) { Got g; g.type = Got::Int; g.i = v; return g; }
Got f(float v) { Got g; g.type = Got::F32; g.d = v; return g; }
Got d(double v) { Got g; g.type = Got::F64; g.d = v; return g; }
Got s(const std::string& v) { Got g; g.type = Got::Str; g.s = v; return g; }
Got l(const std::vector<std::uint8_t>& v) {
  Got g;
  g.type = Got::Ints;
  g.list.assign(v.begin(), v.end());
  return g;
}

void add(Fields& out, const Pose& m) {
  out = {{"robot_id", i(m.robot_id)}, {"seq", i(m.seq)}, {"source_time", d(m.source_time)},
         {"stamp", d(m.stamp)}, {"x", f(m.x)}, {"z", f(m.z)}, {"heading", f(m.heading)},
         {"tracking_valid", i(m.tracking_valid)}};
}

void add(Fields& out, const MapMsg& m) {
  out = {{"robot_id", i(kNoRobot)}, {"seq", i(m.seq)}, {"stamp", d(m.stamp)},
         {"rows", i(m.rows)}, {"cols", i(m.cols)}, {"cell_size", f(m.cell_size)},
         {"origin_x", f(m.origin_x)}, {"origin_z", f(m.origin_z)},
         {"coverage_count", i(m.coverage_count)}, {"explored_fraction", f(m.explored_fraction)},
         {"step", i(m.step)}, {"encoding", i(m.encoding)}, {"planes", i(m.planes())}};
  out["occupancy"] = l(m.occupancy);
  out["occupancy_sum"] = i(std::accumulate(m.occupancy.begin(), m.occupancy.end(), 0LL));
  if (m.visits) {
    out["visits"] = l(*m.visits);
    out["visits_sum"] = i(std::accumulate(m.visits->begin(), m.visits->end(), 0LL));
  }
  out["data_len"] = i(static_cast<std::int64_t>(encode(m).size()) - 52);
}

void add(Fields& out, const MapRequest& m) {
  out = {{"robot_id", i(m.robot_id)}, {"planes", i(m.planes)}};
}

void add(Fields& out, const Observation& m) {
  out = {{"robot_id", i(m.robot_id)}, {"seq", i(m.seq)}, {"stamp", d(m.stamp)},
         {"count", i(static_cast<std::int64_t>(m.entries.size()))}};
  for (std::size_t k = 0; k < m.entries.size(); ++k) {
    std::string e = "e" + std::to_string(k) + "_";
    out[e + "sensor"] = i(m.entries[k].sensor);
    out[e + "index"] = i(m.entries[k].index);
    out[e + "x"] = f(m.entries[k].x);
    out[e + "z"] = f(m.entries[k].z);
  }
}

void add(Fields& out, const Telemetry& m) {
  out = {{"robot_id", i(m.robot_id)}, {"seq", i(m.seq)}, {"stamp", d(m.stamp)},
         {"dist_left", f(m.dist_left)}, {"dist_right", f(m.dist_right)},
         {"heading_cmd", f(m.heading_cmd)}, {"heading", f(m.heading)},
         {"speed_left", i(m.speed_left)}, {"speed_right", i(m.speed_right)},
         {"mode", i(m.mode)}, {"link", i(m.link)}, {"stop_reason", i(m.stop_reason)},
         {"steps", i(m.steps)}, {"prox_detections", i(m.prox_detections)},
         {"image_detections", i(m.image_detections)}, {"images", i(m.images)},
         {"link_errors", i(m.link_errors)}, {"path_length", f(m.path_length)}};
}

void add(Fields& out, const Heartbeat& m) {
  out = {{"robot_id", i(m.robot_id)}, {"seq", i(m.seq)}, {"stamp", d(m.stamp)},
         {"role", i(m.role)}, {"state", i(m.state)}, {"uptime_ms", i(m.uptime_ms)}};
}

void add(Fields& out, const Event& m) {
  out = {{"robot_id", i(m.robot_id)}, {"seq", i(m.seq)}, {"stamp", d(m.stamp)},
         {"mission_time", d(m.mission_time)}, {"explored_fraction", f(m.explored_fraction)},
         {"event", i(m.event)}, {"reason", s(m.reason)}};
}

void add(Fields& out, const TrackingStatus& m) {
  out = {{"robot_id", i(m.robot_id)}, {"seq", i(m.seq)}, {"stamp", d(m.stamp)},
         {"rate_hz", f(m.rate_hz)}, {"age", f(m.age)}, {"state", i(m.state)},
         {"rejected", i(m.rejected)}};
}

void add(Fields& out, const ObsAck& m) {
  out = {{"robot_id", i(m.robot_id)}, {"seq", i(m.seq)}, {"stamp", d(m.stamp)},
         {"obs_epoch", i(m.obs_epoch)}, {"next_seq", i(m.next_seq)},
         {"acked", l(std::vector<std::uint8_t>(m.acked.begin(), m.acked.end()))}};
}

std::string show(const mas::vectors::Value& v) {
  std::ostringstream o;
  std::visit([&](const auto& x) {
    using T = std::decay_t<decltype(x)>;
    if constexpr (std::is_same_v<T, std::vector<std::int64_t>>) {
      o << "[" << x.size() << " ints]";
    } else {
      o << x;
    }
  }, v);
  return o.str();
}

std::string show(const Got& g) {
  switch (g.type) {
    case Got::Int: return std::to_string(g.i);
    case Got::F32:
    case Got::F64: { std::ostringstream o; o.precision(17); o << g.d; return o.str(); }
    case Got::Str: return "\"" + g.s + "\"";
    case Got::Ints: return "[" + std::to_string(g.list.size()) + " ints]";
  }
  return "?";
}

bool same(const mas::vectors::Value& want, const Got& got) {
  if (auto p = std::get_if<double>(&want)) {
    if (got.type == Got::F32) return static_cast<float>(*p) == static_cast<float>(got.d);
    if (got.type == Got::F64) return *p == got.d;
    return got.type == Got::Int && *p == static_cast<double>(got.i);
  }
  if (auto p = std::get_if<std::int64_t>(&want)) {
    if (got.type == Got::Int) return *p == got.i;
    if (got.type == Got::F32 || got.type == Got::F64) return static_cast<double>(*p) == got.d;
    return got.type == Got::Ints && got.list == std::vector<std::int64_t>{*p};
  }
  if (auto p = std::get_if<std::string>(&want)) return got.type == Got::Str && *p == got.s;
  auto list = std::get<std::vector<std::int64_t>>(want);
  return got.type == Got::Ints && list == got.list;
}

}  // namespace

Fields fields_of(const Message& m) {
  Fields out;
  std::visit([&](const auto& v) {
    add(out, v);
    out["epoch"] = i(v.epoch);  // the header's sender epoch, every kind
  }, m);
  return out;
}

std::vector<std::string> mismatches(const mas::vectors::Vector& v, const Message& m) {
  Fields got = fields_of(m);
  std::vector<std::string> bad;
  for (const auto& [key, want] : v.fields) {
    auto it = got.find(key);
    if (it == got.end())
      bad.push_back(key + ": not produced by the decoder");
    else if (!same(want, it->second))
      bad.push_back(key + ": want " + show(want) + ", got " + show(it->second));
  }
  return bad;
}

}  // namespace mas::bus::testing
