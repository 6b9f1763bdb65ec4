// Configuration of one agent host: every setting with its TOML key, type, range and help text
// in one table, loaded from a TOML file and overridden from the command line. Unknown keys, bad
// types and out-of-range values are errors that name the key.
#pragma once

#include <array>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "agent_host/control/hybrid_controller.hpp"
#include "agent_host/control/target_detector.hpp"

namespace agent_host::app {

struct AgentConfig {
  // [robot]
  int robot_id = 1;                 // 0..65534, the bus robot id and mocap body id
  std::string device;               // serial device: RFCOMM tty or HIL pty (required)
  // [bus]
  std::string bus_prefix = "mas";
  std::string zenoh_config;         // Zenoh JSON5 file; empty: client mode + connect below
  std::string zenoh_mode = "client";
  std::vector<std::string> connect{"tcp/127.0.0.1:7447"};
  std::vector<std::string> listen;
  // [control]
  double rate_hz = 10.0;            // control steps per mission second
  double time_scale = 1.0;          // mission seconds per wall second (MAS_TIME_SCALE)
  std::optional<double> time_origin;  // Unix s (MAS_TIME_ORIGIN); unset: start time
  double peer_charge = 100.0;       // Q_j given to every peer (eq. 4-9)
  double peer_timeout_s = 2.0;      // peers whose pose is older are ignored
  double status_period_s = 1.0;     // one status log line per this many wall seconds
  // [link]
  int reply_timeout_ms = 150;
  double connect_timeout_s = 10.0;  // keep trying the first connection this long (wall s)
  double device_wait_s = 60.0;      // a device path that does not exist: wait this long (mission s)
  int watchdog_ms = 500;            // our firmware's command watchdog; 0 off
  bool speed_lease = true;          // streaming: speeds carry the time their pose has left
  int stream_rate_hz = 20;          // our firmware's sensor packets per mission second; 0 polls
  double stream_budget_bps = 0;     // streaming byte budget, B per mission s; 0: measured (ramp)
  double stream_start_budget_bps = 6400;  // where the measured budget's ramp starts
  int backoff_min_ms = 250;
  int backoff_max_ms = 8000;
  int failures_to_reconnect = 3;
  int max_prox_gap_ms = 90;         // mission ms; bound on proximity age while images stream
  // [camera]
  bool camera = true;
  double camera_rate_hz = 0.0;      // images per mission second; 0: as fast as the link allows
  bool camera_grey = false;         // fetch grey (half the bytes) instead of RGB565
  int camera_width = 40, camera_height = 40, camera_zoom = 8;
  int strip_rows = 0;               // rows per image strip; 0: automatic
  int camera_orientation = -1;      // -1: as the firmware reports; 0..3 (hal.h EPK_CAM_*) overrides
  // [ir] the host's calibration of this robot's proximity sensors
  bool ir_calibrate = true;         // K at start-up (robot in open space), then read back offsets
  std::array<int, 8> ir_offsets{};  // subtracted from each reading (clamped at 0); measured by K
  int ir_samples = 16;              // readings averaged before and after K
  std::string ir_calibration_file;  // JSON record of the start-up calibration; empty: log only
  // [wheel]
  std::array<double, 2> wheel_factors{1.0, 1.0};  // commanded left, right speeds multiplied by these
  // Controller and detector parameters ([planner], [charge], [avoidance], [heading], [safety],
  // [grid], [stuck], [escape], [detector]): the named configuration control.controller
  // ("default", or "thesis": Appendix C as printed) with the other keys applied over it.
  std::string controller_name = "default";
  control::ControllerParams controller;
  control::DetectorParams detector;
};

// One configuration key: "section.name", its help text, and how to read and show it.
struct ConfigKey {
  std::string path;
  std::string type;  // "int", "float", "bool", "string", "list of 8 floats"...
  std::string help;
  std::function<std::string(const std::string& text)> set_text;  // "" or the error
  std::function<std::string()> show;                              // TOML value text
};
// The table of every key, bound to `cfg` (setters write into it).
std::vector<ConfigKey> config_keys(AgentConfig& cfg);

// Loads a TOML document over `cfg`. Returns the errors found (each names file, line and key).
// A control.controller key is applied first, whatever its place in the file, so the other keys
// override the named configuration; with apply_controller false (the command line named one)
// it is only checked.
std::vector<std::string> load_toml(AgentConfig& cfg, const std::string& toml_text, const std::string& source,
                                   bool apply_controller = true);
std::vector<std::string> load_toml_file(AgentConfig& cfg, const std::string& path, bool apply_controller = true);
// Sets cfg.controller to the named configuration (cfg.controller_name); error message or "".
std::string apply_controller_preset(AgentConfig& cfg, const std::string& name);
// Sets "section.name" from command-line text; error message or "".
std::string set_key(AgentConfig& cfg, const std::string& path, const std::string& value);
// Cross-field and range checks not tied to one key (device given, controller consistency).
std::vector<std::string> validate(const AgentConfig& cfg);
// The effective configuration as a TOML document (for --print-config and the run log).
std::string to_toml(AgentConfig& cfg);
// "section.key = value" of every key that differs from a fresh configuration with the same
// named controller, comma separated (the start-up log line that shows per-robot overrides).
std::string changed_settings(AgentConfig& cfg);
// MAS_TIME_SCALE / MAS_TIME_ORIGIN from the environment (protocol/bus.md "Clock").
std::vector<std::string> apply_environment(AgentConfig& cfg);

}  // namespace agent_host::app
