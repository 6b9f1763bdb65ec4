// What the agent host receives from the bus, decoded and checked: the latest pose of every
// robot, the latest map, the run lifecycle. Filled from zenoh callback threads, read once per
// control step. Malformed payloads are counted per reason and dropped, never thrown.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "log.hpp"
#include "mas_protocol/bus.hpp"
#include "mas_protocol/seq.hpp"

namespace agent_host::app {

struct TimedPose {
  mas::bus::Pose pose;
  double received = 0;  // mission time of receipt, s
};

// Run lifecycle as the agent needs it.
struct RunState {
  bool complete = false;      // EVENT_COMPLETE seen (sticky until a new start)
  bool aborted = false;       // EVENT_ABORT seen
  bool dropped = false;       // EVENT_ROBOT_DROPPED for this robot
  uint32_t starts = 0;        // EVENT_START count (a new run resets the controller)
  bool stop() const { return complete || aborted || dropped; }
};

struct InboxSnapshot {
  std::optional<TimedPose> own;
  std::vector<TimedPose> peers;                          // fresh ones only
  std::shared_ptr<const mas::bus::MapMsg> new_map;       // set once per received map
  RunState run;
  uint64_t maps = 0, poses = 0, events = 0;             // accepted so far
  uint64_t server_restarts = 0;                          // new map epochs seen (after the first)
};

class BusInbox {
 public:
  BusInbox(uint16_t robot_id, std::string prefix, RejectCounter& rejects)
      : id_(robot_id), prefix_(std::move(prefix)), rejects_(rejects) {}

  // `key` is the sample's key expression, `now` the mission time of receipt.
  void on_pose(std::string_view key, const uint8_t* data, std::size_t n, double now);
  void on_map(const uint8_t* data, std::size_t n, double now);
  void on_event(const uint8_t* data, std::size_t n);

  // Peers whose pose is older than `peer_timeout` (mission s) are left out.
  InboxSnapshot snapshot(double now, double peer_timeout);
  // This robot's newest pose, between snapshots (takes nothing from the next one).
  std::optional<TimedPose> own_pose();

 private:
  const uint16_t id_;
  const std::string prefix_;
  RejectCounter& rejects_;
  std::mutex mu_;
  std::map<uint16_t, TimedPose> poses_;
  // A pose is judged against the robot's last accepted one, as the state server does
  // (state_server/plausibility.py): it may be at most kMaxSpeedCmS x (stamp difference) +
  // kPoseSlackCm away. A farther one is rejected (implausible_pose) unless kReanchorAfter of
  // them in a row agree with one another by the same rule (a robot picked up and put down, a
  // mocap body re-assigned): a forged pose with a fresh stamp cannot move a robot.
  static constexpr double kMaxSpeedCmS = 13.0;   // 1000 steps/s x 0.01288 cm/step = 12.9 cm/s
  static constexpr double kPoseSlackCm = 10.0;
  static constexpr int kReanchorAfter = 3;
  struct PoseTrack {
    float x = 0, z = 0;
    double stamp = 0;
    int far_run = 0;                             // consecutive consistent implausible poses
    float far_x = 0, far_z = 0;
    double far_stamp = 0;
  };
  std::map<uint16_t, PoseTrack> tracks_;
  std::shared_ptr<const mas::bus::MapMsg> map_;
  bool map_new_ = false;
  // Map revisions by the server's epoch (protocol/bus.md): a restarted server is new once its
  // old epoch has been silent for kTakeoverS of mission time (ten of its maps), so a forged
  // fresh epoch is refused while the real server publishes; an older or repeated revision is
  // dropped, a forged far jump neither taken nor able to freeze us.
  mas::bus::SeqTracker map_seq_{mas::bus::SeqTracker::kMaxJump, mas::bus::SeqTracker::kResyncAfter,
                                mas::bus::SeqTracker::kTakeoverS};
  // The last run event as (epoch, seq, event, robot): event/last repeats the live one exactly;
  // the tool sends all its events with seq 0, so kind and robot tell those apart.
  std::optional<std::tuple<uint32_t, uint32_t, uint8_t, uint16_t>> last_event_;
  RunState run_;
  uint64_t maps_ = 0, poses_accepted_ = 0, events_ = 0;
};

}  // namespace agent_host::app
