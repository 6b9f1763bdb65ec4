// Decoding and bookkeeping of received bus samples (poses, map, events) with reject counting.
#include "bus_inbox.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace agent_host::app {

namespace bus = mas::bus;

void BusInbox::on_pose(std::string_view key, const uint8_t* data, std::size_t n, double now) {
  auto d = bus::decode_as<bus::Pose>(data, n);
  if (!d.ok()) return rejects_.reject(bus::reason_name(d.reason), "pose on " + std::string(key) + ": " + d.detail);
  // The key names the robot: <prefix>/pose/<id>; a payload for another robot is not trusted.
  const auto slash = key.rfind('/');
  const std::string id_text(key.substr(slash == std::string_view::npos ? 0 : slash + 1));
  char* end = nullptr;
  const long id = std::strtol(id_text.c_str(), &end, 10);
  if (id_text.empty() || *end != '\0' || id != d.value.robot_id)
    return rejects_.reject("unknown_robot", "pose of robot " + std::to_string(d.value.robot_id) + " on " + std::string(key));
  const bus::Pose& p = d.value;
  if (!std::isfinite(p.stamp) || !std::isfinite(p.x) || !std::isfinite(p.z))
    return rejects_.reject("bad_value", "pose of robot " + std::to_string(p.robot_id) + " with a non-finite field");
  std::lock_guard<std::mutex> lock(mu_);
  const auto allowed = [](double dt) { return kMaxSpeedCmS * std::max(dt, 0.0) + kPoseSlackCm; };
  const auto known = tracks_.find(p.robot_id);
  if (known != tracks_.end()) {
    PoseTrack& t = known->second;
    const double jump = std::hypot(p.x - t.x, p.z - t.z);
    if (jump > allowed(p.stamp - t.stamp)) {
      const bool follows = t.far_run > 0 && std::hypot(p.x - t.far_x, p.z - t.far_z) <= allowed(p.stamp - t.far_stamp);
      t.far_run = follows ? t.far_run + 1 : 1;
      t.far_x = p.x, t.far_z = p.z, t.far_stamp = p.stamp;
      if (t.far_run < kReanchorAfter) {
        char what[160];
        std::snprintf(what, sizeof what, "pose of robot %u %.1f cm from its last in %.2f s (at most %.1f)",
                      static_cast<unsigned>(p.robot_id), jump, p.stamp - t.stamp, allowed(p.stamp - t.stamp));
        return rejects_.reject("implausible_pose", what);
      }
      log_warn("robot " + std::to_string(p.robot_id) + "'s poses re-anchored " + std::to_string(static_cast<int>(jump + 0.5)) +
               " cm away (" + std::to_string(kReanchorAfter) + " consistent poses: moved by hand or a body re-assigned)");
    }
  }
  tracks_[p.robot_id] = PoseTrack{p.x, p.z, p.stamp};
  poses_[p.robot_id] = TimedPose{p, now};
  ++poses_accepted_;
}

void BusInbox::on_map(const uint8_t* data, std::size_t n, double now) {
  auto d = bus::decode_as<bus::MapMsg>(data, n);
  if (!d.ok()) return rejects_.reject(bus::reason_name(d.reason), "map: " + d.detail);
  if (d.value.rows == 0 || d.value.cols == 0) return rejects_.reject("bad_value", "map of zero size");
  std::lock_guard<std::mutex> lock(mu_);
  const uint32_t before = map_seq_.last();
  const std::optional<uint32_t> epoch_before = map_seq_.epoch();
  const auto v = map_seq_.check(d.value.epoch, d.value.seq, now);
  if (!v.accept) {
    // The periodic map and the reply to map/current can cross: an older or the same revision
    // is dropped quietly. A far jump ahead is not the server's (it counts by 1); nor is another
    // epoch while the server's maps keep coming (a restarted server's old epoch falls silent).
    const std::string_view why(v.reason);
    if (why == "seq_jump")
      rejects_.reject("seq_jump", "map seq " + std::to_string(d.value.seq) + " after " + std::to_string(before));
    else if (why == "epoch_conflict" || why == "stale_epoch")
      rejects_.reject(v.reason, "map of epoch " + std::to_string(d.value.epoch) + " while epoch " +
                                    std::to_string(epoch_before.value_or(0)) + " is live");
    return;
  }
  if (v.reclaim)
    log_warn("maps of epoch " + std::to_string(d.value.epoch) + " again: the takeover by epoch " +
             std::to_string(epoch_before.value_or(0)) + " is undone (too few maps of it to be a restarted server)");
  else if (v.restart) log_info("the state server restarted: its maps resume at revision " + std::to_string(d.value.seq));
  if (v.resync) log_warn("map revisions re-anchored at " + std::to_string(d.value.seq));
  map_ = std::make_shared<const bus::MapMsg>(std::move(d.value));
  map_new_ = true;
  ++maps_;
}

void BusInbox::on_event(const uint8_t* data, std::size_t n) {
  auto d = bus::decode_as<bus::Event>(data, n);
  if (!d.ok()) return rejects_.reject(bus::reason_name(d.reason), "event: " + d.detail);
  const bus::Event& e = d.value;
  if (e.event == bus::EVENT_ESCAPE || e.event == bus::EVENT_CAMERA_OFF)
    return;  // an agent's own sequence: not a run event
  std::lock_guard<std::mutex> lock(mu_);
  // event/last and the live one: the same sender (epoch), seq, event and robot.
  const auto id = std::make_tuple(e.epoch, e.seq, e.event, e.robot_id);
  if (last_event_ && *last_event_ == id) return;
  last_event_ = id;
  ++events_;
  switch (e.event) {
    case bus::EVENT_START:
      run_ = RunState{};
      run_.starts = events_;
      log_info("run started" + (e.reason.empty() ? std::string() : ": " + e.reason));
      break;
    case bus::EVENT_COMPLETE:
      run_.complete = true;
      log_info("run complete at " + std::to_string(static_cast<int>(e.explored_fraction * 100.0f + 0.5f)) + " % explored");
      break;
    case bus::EVENT_ABORT:
      run_.aborted = true;
      log_warn("run aborted" + (e.reason.empty() ? std::string() : ": " + e.reason));
      break;
    case bus::EVENT_ROBOT_DROPPED:
      if (e.robot_id == id_) {
        run_.dropped = true;
        log_warn("this robot was dropped from the run" + (e.reason.empty() ? std::string() : ": " + e.reason));
      }
      break;
    default:
      rejects_.reject("bad_value", "event code " + std::to_string(e.event));
  }
}

std::optional<TimedPose> BusInbox::own_pose() {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = poses_.find(id_);
  if (it == poses_.end()) return std::nullopt;
  return it->second;
}

InboxSnapshot BusInbox::snapshot(double now, double peer_timeout) {
  InboxSnapshot s;
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [id, tp] : poses_) {
    if (id == id_) s.own = tp;
    else if (now - tp.received <= peer_timeout) s.peers.push_back(tp);
  }
  if (map_new_) s.new_map = map_;
  map_new_ = false;
  s.run = run_;
  s.maps = maps_;
  s.poses = poses_accepted_;
  s.events = events_;
  s.server_restarts = map_seq_.restarts;
  return s;
}

}  // namespace agent_host::app
