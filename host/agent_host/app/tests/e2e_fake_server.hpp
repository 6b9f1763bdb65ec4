// The rest of a mission as one agent host sees it, for the end-to-end tests: a listening Zenoh
// session that publishes the state server's map (10 per second) and the tracking bridge's pose
// of one robot (50 per second, switchable), stamped on a mission clock, and keeps the agent's
// telemetry and heartbeats.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "agent_host/bus/bus.hpp"
#include "e2e_helpers.hpp"
#include "mas_protocol/bus.hpp"

namespace agent_host::e2e {

class FakeServer {
 public:
  // Mission time = origin + (unix - origin) * scale (protocol/bus.md "Clock"); the agent gets
  // the same clock from MAS_TIME_SCALE / MAS_TIME_ORIGIN (env()).
  FakeServer(std::string prefix, uint16_t robot, double scale = 1.0)
      : prefix_(std::move(prefix)), robot_(robot), scale_(scale), origin_(unix_now()), endpoint_(free_endpoint()),
        session_(agent::bus::Session::listen_on(endpoint_)) {
    namespace bus = mas::bus;
    tsub_ = session_.declare_subscriber(bus::key_telemetry(prefix_, robot_), [this](const agent::bus::Sample& s) {
      auto d = bus::decode_as<bus::Telemetry>(s.payload.data, s.payload.size);
      std::lock_guard<std::mutex> l(mu_);
      if (d.ok()) telemetry_.push_back(d.value);
    });
    hsub_ = session_.declare_subscriber(bus::key_heartbeat(prefix_, "agent", robot_), [this](const agent::bus::Sample& s) {
      auto d = bus::decode_as<bus::Heartbeat>(s.payload.data, s.payload.size);
      std::lock_guard<std::mutex> l(mu_);
      if (d.ok()) heartbeats_.push_back(d.value.state);
    });
    thread_ = std::thread([this] { run(); });
  }
  ~FakeServer() {
    done_ = true;
    thread_.join();
  }

  const std::string& endpoint() const { return endpoint_; }
  std::map<std::string, std::string> env() const {
    return {{"MAS_TIME_SCALE", std::to_string(scale_)}, {"MAS_TIME_ORIGIN", std::to_string(origin_)}};
  }
  double mission_now() const { return origin_ + (unix_now() - origin_) * scale_; }
  // Off: no pose is published once this returns.
  void set_posing(bool on) {
    std::lock_guard<std::mutex> l(pose_mu_);
    posing_ = on;
  }
  // Maps off (the state server gone) or on again, under `epoch` (a restarted server's is new).
  void set_mapping(bool on, uint32_t epoch = 0) {
    std::lock_guard<std::mutex> l(pose_mu_);
    mapping_ = on;
    if (epoch != 0) map_epoch_ = epoch;
  }
  uint32_t map_epoch() {
    std::lock_guard<std::mutex> l(pose_mu_);
    return map_epoch_;
  }
  // A map as someone else on the bus would publish it.
  void put_map(uint32_t seq, uint32_t epoch) {
    mas::bus::MapMsg m;
    m.seq = seq;
    m.epoch = epoch;
    m.rows = 120;
    m.cols = 240;
    m.occupancy.assign(120 * 240, 127);
    session_.put(mas::bus::key_map(prefix_), agent::bus::Bytes(mas::bus::encode(m)));
  }
  // Mission stamp of the last pose published.
  double last_pose_stamp() {
    std::lock_guard<std::mutex> l(pose_mu_);
    return last_stamp_;
  }
  mas::bus::Telemetry last_telemetry() {
    std::lock_guard<std::mutex> l(mu_);
    return telemetry_.empty() ? mas::bus::Telemetry{} : telemetry_.back();
  }
  std::size_t telemetry_count() {
    std::lock_guard<std::mutex> l(mu_);
    return telemetry_.size();
  }
  std::vector<uint8_t> heartbeat_states() {
    std::lock_guard<std::mutex> l(mu_);
    return heartbeats_;
  }

 private:
  void run() {
    namespace bus = mas::bus;
    bus::MapMsg map;  // all unknown: every cell attracts
    map.rows = 120;
    map.cols = 240;
    map.occupancy.assign(120 * 240, 127);
    auto pub = session_.declare_publisher(bus::key_pose(prefix_, robot_), agent::bus::qos::pose());
    for (uint32_t seq = 0; !done_; ++seq) {
      if (std::lock_guard<std::mutex> l(pose_mu_); seq % 5 == 0 && mapping_) {
        map.seq = 1 + seq / 5;
        map.epoch = map_epoch_;
        session_.put(bus::key_map(prefix_), agent::bus::Bytes(bus::encode(map)));
      }
      if (std::lock_guard<std::mutex> l(pose_mu_); posing_) {  // the switch, the stamp and the publication together
        bus::Pose p;
        p.robot_id = robot_, p.seq = seq, p.stamp = mission_now(), p.x = 60, p.z = 120, p.tracking_valid = true;
        pub.put(agent::bus::Bytes(bus::encode(p)));
        last_stamp_ = p.stamp;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  const std::string prefix_;
  const uint16_t robot_;
  const double scale_, origin_;
  const std::string endpoint_;
  agent::bus::Session session_;
  agent::bus::Subscriber tsub_, hsub_;
  std::mutex mu_;
  std::vector<mas::bus::Telemetry> telemetry_;
  std::vector<uint8_t> heartbeats_;
  std::mutex pose_mu_;
  double last_stamp_ = 0;  // guarded by pose_mu_
  bool posing_ = true;     // guarded by pose_mu_, as the two below
  bool mapping_ = true;
  uint32_t map_epoch_ = mas::bus::process_epoch();
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace agent_host::e2e
