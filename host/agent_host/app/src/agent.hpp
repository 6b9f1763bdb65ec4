// One agent host: the control loop that wires the e-puck link, the hybrid controller and the
// bus (subscriptions to poses, map and run events; observations, telemetry and heartbeat).
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "agent_host/bus/bus.hpp"
#include "agent_host/control/hybrid_controller.hpp"
#include "agent_host/link/link.hpp"
#include "bus_inbox.hpp"
#include "clock_sync.hpp"
#include "config.hpp"
#include "log.hpp"
#include "mission_clock.hpp"
#include "obs_outbox.hpp"
#include "prox_age.hpp"

namespace agent_host::app {

namespace lk = agent::link;  // ("link" alone is the POSIX function)

// Process exit codes (see --help).
enum ExitCode { kExitOk = 0, kExitRuntime = 1, kExitUsage = 2 };

class Agent {
 public:
  explicit Agent(AgentConfig cfg);
  ~Agent();

  // Opens the robot link and the bus; false (with the reason logged) if either cannot be had.
  // A device path that does not exist is waited for (link.device_wait_s of mission time) with
  // the bus open: heartbeat `starting`, telemetry with the link down. `stop` cancels a start-up
  // that is still waiting for the robot.
  bool start(const std::atomic<bool>& stop);
  // Runs control steps until `stop` becomes true, then stops the robot. Returns the exit code.
  int run(const std::atomic<bool>& stop);

 private:
  struct Totals {  // cumulative counts reported in telemetry
    uint32_t steps = 0, prox_detections = 0, image_detections = 0, images = 0;
    uint32_t planner_steps = 0, geodesic_steps = 0;  // steps steered by the planner; of them, on the geodesic field
    double path_length_cm = 0;
    std::optional<mas::bus::Pose> last_pose;
  };

  // Start-up IR calibration (ir.calibrate) and its record; false when the robot never answered.
  bool calibrate_at_start(lk::Clock::duration patience, const std::atomic<bool>& stop);
  bool device_exists() const;
  // Until the device path exists (true), `stop`, or mission time `give_up_at` (false, logged).
  bool wait_for_device(const std::atomic<bool>& stop, double give_up_at);
  // The Zenoh session, its subscriptions and publishers; false (logged as an error, or as a
  // warning when `fatal` is false) if it cannot be opened.
  bool open_bus(bool fatal);
  int16_t wheel(int speed, int side) const;  // a commanded speed times its wheel.factors entry
  void step(double now, lk::Clock::time_point next_wall);
  // The rest of the step until next_wall, cut short to send zero speeds at the moment the
  // newest own pose turns older than safety.max_pose_age_s (not only at the next step).
  void fill_rest(lk::Clock::time_point next_wall, bool image_due, lk::StepResult& r);
  // Wall time the newest own pose turns stale (min() if it is); max() while commanded to stand.
  lk::Clock::time_point drive_deadline();
  void warn_camera_off();  // once per reason: "camera off: <why>" (tools/mas prints it)
  void publish_camera_off();  // the same as a bus event, once the session is up
  void publish_telemetry(double now, const control::ControllerOutputs& out, lk::LinkState ls,
                         const std::optional<mas::bus::Pose>& own);
  void publish_heartbeat(double now, uint8_t state);
  void publish_escape(double now, const control::EscapeEvent& e);
  void log_status(double now);
  void fetch_late_joiner_state();
  void track_path(const mas::bus::Pose& p);

  AgentConfig cfg_;
  // Observations published and not yet acknowledged by the state server (published again).
  ObsOutbox outbox_{static_cast<uint16_t>(cfg_.robot_id), mas::bus::process_epoch()};
  MissionClock clock_;
  RejectCounter rejects_;
  BusInbox inbox_;
  control::HybridController controller_;
  lk::Link link_;
  std::unique_ptr<agent::bus::Session> session_;
  agent::bus::Publisher obs_pub_, telemetry_pub_, heartbeat_pub_, event_pub_;
  agent::bus::Subscriber pose_sub_, map_sub_, event_sub_, ack_sub_;

  lk::WheelSpeeds command_{};         // last controller output, sent with the next poll
  control::ControllerOutputs last_out_;
  lk::LinkState last_link_ = lk::LinkState::Down;
  std::optional<lk::Sample> last_sample_;
  std::optional<mas::serial::Image> pending_image_;  // fetched last step, detected this step
  int64_t steps_left0_ = 0, steps_right0_ = 0;
  bool have_steps0_ = false;
  Totals totals_;
  uint32_t obs_seq_ = 0, telemetry_seq_ = 0, heartbeat_seq_ = 0, escape_seq_ = 0, camera_off_seq_ = 0;
  bool camera_off_unsent_ = false;
  float last_explored_ = 0;  // explored_fraction of the last map received
  uint32_t last_run_starts_ = 0;
  double start_mission_ = 0, next_heartbeat_ = 0, next_image_ = 0;
  double process_start_ = 0;  // mission time start() began (heartbeat uptime)
  bool bus_warned_ = false;   // a failed session while waiting for the device, said once
  lk::Clock::time_point next_status_{};
  uint64_t bus_errors_ = 0;
  std::string warned_camera_;
  bool warned_images_ = false;
  uint64_t logged_heals_ = 0;  // link heals already logged
  uint64_t maps_seen_ = 0;     // the inbox's map count at last_map_at_
  double last_map_at_ = -1;    // mission time a map last arrived (state server alive)
  bool holding_ = false;       // no map for kServerSilenceS: robot held
  double pose_age_ = -1;
  uint64_t pose_stops_ = 0;    // zero speeds sent mid-step as the own pose turned stale
  // The oldest the own pose was (mission s) while speeds other than zero were in effect: the
  // age at which a stale pose stopped a driving robot (the bound is safety.max_pose_age_s plus
  // the few ms the stop takes); -1 before any such stop.
  double stale_drive_max_s_ = -1;
  void bound_drive();  // tells the link when the own pose turns stale (drive_deadline())
  void note_stale_drive(double age_s) { stale_drive_max_s_ = std::max(stale_drive_max_s_, age_s); }
  uint64_t late_steps_ = 0;    // steps that started a period or more late (mission s of the worst)
  double worst_late_s_ = 0;
  const std::atomic<bool>* stop_ = nullptr;  // run()'s flag, for waits inside a step
  ProxAge prox_age_;  // of the sample each step uses (status line)
  ProxAge robot_age_;  // the same from the robot's sample (link Sample::sampled)
  unsigned logged_resumed_ = 0, logged_budget_ = 0;  // camera-back-on and stream-pace lines logged
  InboxSnapshot last_snap_;
  std::unique_ptr<ClockSync> clock_sync_;  // after session_: stops before the session closes
};

}  // namespace agent_host::app
