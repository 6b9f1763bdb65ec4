// The agent host's configuration table and its TOML loader: one entry per key, so the file
// format, the command-line flags, --help and --print-config can never disagree.
#include "config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

namespace agent_host::app {
namespace {

namespace ctl = agent_host::control;

std::string trim(std::string s) {
  const auto a = s.find_first_not_of(" \t");
  const auto b = s.find_last_not_of(" \t");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  if (trim(text).empty()) return out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(trim(item));
  return out;
}

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  std::string s = o.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // keep it a TOML float
  return s;
}

std::string quote(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return q + "\"";
}

bool parse_long(const std::string& t, long& out) {
  const std::string s = trim(t);
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtol(s.c_str(), &end, 10);
  return errno == 0 && *end == '\0';
}

bool parse_double(const std::string& t, double& out) {
  const std::string s = trim(t);
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return *end == '\0' && std::isfinite(out);
}

std::string range_error(double v, double lo, double hi) {
  return "value " + fmt(v) + " is out of range [" + fmt(lo) + ", " + fmt(hi) + "]";
}

// --- key builders ------------------------------------------------------------------------------

template <class T>
ConfigKey integer(std::string path, std::string help, T& ref, long lo, long hi) {
  return {path, "int", help + " [" + std::to_string(lo) + ".." + std::to_string(hi) + "]",
          [&ref, lo, hi](const std::string& t) -> std::string {
            long v;
            if (!parse_long(t, v)) return "expected an integer, got '" + t + "'";
            if (v < lo || v > hi) return range_error(static_cast<double>(v), lo, hi);
            ref = static_cast<T>(v);
            return "";
          },
          [&ref] { return std::to_string(ref); }};
}

ConfigKey real(std::string path, std::string help, double& ref, double lo, double hi, double scale = 1.0) {
  return {path, "float", help + " [" + fmt(lo) + ".." + fmt(hi) + "]",
          [&ref, lo, hi, scale](const std::string& t) -> std::string {
            double v;
            if (!parse_double(t, v)) return "expected a number, got '" + t + "'";
            if (v < lo || v > hi) return range_error(v, lo, hi);
            ref = v * scale;
            return "";
          },
          [&ref, scale] { return fmt(ref / scale); }};
}

ConfigKey boolean(std::string path, std::string help, bool& ref) {
  return {path, "bool", help,
          [&ref](const std::string& t) -> std::string {
            const std::string s = trim(t);
            if (s == "true" || s == "1" || s == "yes" || s == "on") ref = true;
            else if (s == "false" || s == "0" || s == "no" || s == "off") ref = false;
            else return "expected true or false, got '" + t + "'";
            return "";
          },
          [&ref] { return std::string(ref ? "true" : "false"); }};
}

ConfigKey string(std::string path, std::string help, std::string& ref) {
  return {path, "string", help,
          [&ref](const std::string& t) { ref = t; return std::string(); },
          [&ref] { return quote(ref); }};
}

ConfigKey string_list(std::string path, std::string help, std::vector<std::string>& ref) {
  return {path, "list of strings", help,
          [&ref](const std::string& t) { ref = split_list(t); return std::string(); },
          [&ref] {
            std::string s = "[";
            for (std::size_t i = 0; i < ref.size(); ++i) s += (i ? ", " : "") + quote(ref[i]);
            return s + "]";
          }};
}

template <class T, std::size_t N>
ConfigKey array(std::string path, std::string help, std::array<T, N>& ref, double lo, double hi) {
  const bool is_int = std::is_integral<T>::value;
  return {path, "list of " + std::to_string(N) + (is_int ? " ints" : " floats"),
          help + " [" + fmt(lo) + ".." + fmt(hi) + " each]",
          [&ref, lo, hi, is_int](const std::string& t) -> std::string {
            const auto items = split_list(t);
            if (items.size() != N) return "expected " + std::to_string(N) + " values, got " + std::to_string(items.size());
            std::array<T, N> out{};
            for (std::size_t i = 0; i < N; ++i) {
              double v;
              long iv = 0;
              if (is_int ? !parse_long(items[i], iv) : !parse_double(items[i], v))
                return std::string("element ") + std::to_string(i) + ": expected " + (is_int ? "an integer" : "a number") +
                       ", got '" + items[i] + "'";
              if (is_int) v = static_cast<double>(iv);
              if (v < lo || v > hi) return "element " + std::to_string(i) + ": " + range_error(v, lo, hi);
              out[i] = static_cast<T>(v);
            }
            ref = out;
            return "";
          },
          [&ref, is_int] {
            std::string s = "[";
            for (std::size_t i = 0; i < N; ++i) s += (i ? ", " : "") + (is_int ? std::to_string(static_cast<long>(ref[i])) : fmt(ref[i]));
            return s + "]";
          }};
}

template <class E>
ConfigKey choice(std::string path, std::string help, E& ref, std::vector<std::pair<std::string, E>> names) {
  std::string opts;
  for (const auto& n : names) opts += (opts.empty() ? "" : "|") + n.first;
  return {path, "string", help + " (" + opts + ")",
          [&ref, names, opts](const std::string& t) -> std::string {
            for (const auto& n : names)
              if (n.first == trim(t)) { ref = n.second; return ""; }
            return "expected one of " + opts + ", got '" + t + "'";
          },
          [&ref, names] {
            for (const auto& n : names)
              if (n.second == ref) return quote(n.first);
            return std::string("\"?\"");
          }};
}

ConfigKey preset(std::string path, std::string help, AgentConfig& cfg) {
  std::string names;
  for (const auto& n : ctl::controller_preset_names()) names += (names.empty() ? "" : "|") + n;
  return {path, "string", help + " (" + names + ")",
          [&cfg](const std::string& t) { return apply_controller_preset(cfg, trim(t)); },
          [&cfg] { return quote(cfg.controller_name); }};
}

const ConfigKey* find(const std::vector<ConfigKey>& keys, const std::string& path) {
  for (const auto& k : keys)
    if (k.path == path) return &k;
  return nullptr;
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "a list";
    case toml::node_type::table: return "a table";
    default: return "a date/time";
  }
}

// TOML node -> the text form the key's setter parses, with the TOML type checked first.
std::string node_text(const toml::node& n, const std::string& type, std::string& err) {
  auto scalar = [&](const toml::node& e, const std::string& want) -> std::string {
    if (want == "int" || want == "ints") {
      if (auto v = e.value_exact<int64_t>()) return std::to_string(*v);
      err = "expected an integer, got " + type_name(e);
    } else if (want == "float" || want == "floats") {
      if (e.is_integer()) return std::to_string(*e.value_exact<int64_t>());
      if (auto v = e.value_exact<double>()) return fmt(*v);
      err = "expected a number, got " + type_name(e);
    } else if (want == "bool") {
      if (auto v = e.value_exact<bool>()) return *v ? "true" : "false";
      err = "expected true or false, got " + type_name(e);
    } else {
      if (auto v = e.value_exact<std::string>()) {
        if (want == "strings" && v->find(',') != std::string::npos) err = "list items may not contain ','";
        return *v;
      }
      err = "expected a string, got " + type_name(e);
    }
    return "";
  };
  if (type.rfind("list of", 0) != 0) return scalar(n, type);
  const auto* arr = n.as_array();
  if (!arr) {
    err = "expected a list [..], got " + type_name(n);
    return "";
  }
  const std::string elem = type.substr(type.rfind(' ') + 1);  // ints / floats / strings
  std::string text;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string t = scalar(*arr->get(i), elem);
    if (!err.empty()) {
      err = "element " + std::to_string(i) + ": " + err;
      return "";
    }
    text += (i ? "," : "") + t;
  }
  return text;
}

}  // namespace

std::vector<ConfigKey> config_keys(AgentConfig& c) {
  auto& av = c.controller.avoidance;
  auto& pl = c.controller.planner;
  auto& hd = c.controller.heading;
  auto& dt = c.detector;
  auto& st = c.controller.stuck;
  auto& es = c.controller.escape;
  return {
      integer("robot.id", "robot id on the bus (pose, obs, telemetry keys) and the mocap body id", c.robot_id, 0, 65534),
      string("robot.device", "serial device of the robot: an RFCOMM tty (rfcomm bind) or a HIL pty", c.device),
      string("bus.prefix", "key expression prefix of the mission (protocol/bus.md)", c.bus_prefix),
      string("bus.zenoh_config", "Zenoh JSON5 config file (mode, endpoints, TLS); empty: bus.mode + bus.connect", c.zenoh_config),
      string("bus.mode", "Zenoh session mode: client or peer", c.zenoh_mode),
      string_list("bus.connect", "Zenoh endpoints to connect to, e.g. tcp/127.0.0.1:7447", c.connect),
      string_list("bus.listen", "Zenoh endpoints to listen on (peer mode)", c.listen),
      preset("control.controller", "named controller configuration the [planner]..[escape] keys modify: default (thesis plus head-on turn, stuck detection and escapes, the frontier goal and turns that keep the cruise speed) or thesis (Appendix C as printed); applied before every other key", c),
      real("control.rate_hz", "control steps per mission second", c.rate_hz, 0.1, 100),
      real("control.time_scale", "mission seconds per wall second (the environment's MAS_TIME_SCALE wins over the file)", c.time_scale, 0.01, 1000),
      real("control.peer_charge", "charge Q_j of every peer robot (eq. 4-9; thesis 100)", c.peer_charge, 0, 1e9),
      real("control.peer_timeout_s", "peers whose last pose is older than this (mission s) are ignored", c.peer_timeout_s, 0.01, 600),
      real("control.status_period_s", "wall seconds between status log lines", c.status_period_s, 0.1, 3600),
      real("link.connect_timeout_s", "at start-up, keep trying to reach the robot this long (RFCOMM set-up, booting robot), wall s", c.connect_timeout_s, 0, 600),
      real("link.device_wait_s", "a device path that does not exist yet (a hung-up pty, rfcomm not bound yet): wait for it this long, bus up and the robot reported absent, then exit; 0: exit at once, mission s", c.device_wait_s, 0, 86400),
      integer("link.reply_timeout_ms", "wall ms to wait for a binary reply before resynchronising", c.reply_timeout_ms, 10, 10000),
      integer("link.watchdog_ms", "our firmware's command watchdog, ms (0 off; stock firmware has none)", c.watchdog_ms, 0, 65535),
      boolean("link.speed_lease", "streaming with our firmware: every speed command also sets the watchdog to the time left before its proximity (link.max_prox_gap_ms) or pose (safety.max_pose_age_s) turns stale, so the robot stops by itself at that deadline even when this host is late or its stop is lost (serial.md 5.3); false: the watchdog stays link.watchdog_ms", c.speed_lease),
      integer("link.stream_rate_hz", "our firmware streams sensor packets at this rate, per mission second (20..100); 0 polls as with stock firmware", c.stream_rate_hz, 0, 100),
      real("link.stream_budget_bps", "streaming: the robot's output in bytes per mission second (serial.md 9, the -'s' budget), e.g. 95 % of a radio's measured throughput; 0: measured by the agent host (a ramp from link.stream_start_budget_bps, lowered when the radio backs up); 11520 or more: the wire's pace", c.stream_budget_bps, 0, 1e6),
      real("link.stream_start_budget_bps", "streaming with link.stream_budget_bps = 0: the budget the ramp starts at, bytes per mission second (the thesis's slowest measured Bluetooth, 3203 bytes per 0.5 s, so no radio the thesis saw backs up at the start; 11520 or more starts at the wire's pace)", c.stream_start_budget_bps, 1000, 1e6),
      integer("link.backoff_min_ms", "first reconnect delay after the link is lost, wall ms", c.backoff_min_ms, 10, 60000),
      integer("link.backoff_max_ms", "longest reconnect delay (doubling stops here), wall ms", c.backoff_max_ms, 10, 600000),
      integer("link.failures_to_reconnect", "consecutive failed polls that declare the link lost", c.failures_to_reconnect, 1, 100),
      integer("link.max_prox_gap_ms", "bound on the time between proximity samples while images stream, mission ms", c.max_prox_gap_ms, 20, 10000),
      boolean("camera.enabled", "fetch camera images and detect targets", c.camera),
      real("camera.rate_hz", "images per mission second; 0: as fast as the link allows (~2.5 Hz at 40x40 RGB)", c.camera_rate_hz, 0, 30),
      boolean("camera.grey", "fetch grey images (half the bytes of RGB565)", c.camera_grey),
      integer("camera.width", "image width, px", c.camera_width, 1, 255),
      integer("camera.height", "image height, px", c.camera_height, 1, 255),
      integer("camera.zoom", "sensor subsampling: 1, 2, 4 or 8", c.camera_zoom, 1, 8),
      integer("camera.strip_rows", "image rows per strip between polls; 0: automatic", c.strip_rows, 0, 255),
      integer("camera.orientation", "how the camera sensor is mounted: -1 as the firmware reports (ours: the streaming info packet; stock firmware: upright), 0 upright, 1 turned +90, 2 turned -90, 3 upside down", c.camera_orientation, -1, 3),
      boolean("ir.calibrate", "at start-up, with the robot in open space: send K (the firmware averages ~1 s of readings as its offsets), then read the proximity back and use the means as ir.offsets; false for a robot that does not start in open space", c.ir_calibrate),
      array("ir.offsets", "subtracted from each proximity reading ps0..ps7 before the controller (clamped at 0); replaced by the start-up calibration's readback when ir.calibrate is true", c.ir_offsets, 0, 4095),
      integer("ir.samples", "proximity readings averaged before and after the start-up K", c.ir_samples, 1, 256),
      string("ir.calibration_file", "JSON file the start-up calibration is written to (epuck-mas: <run>/agent-<id>-calibration.json); empty: the log only", c.ir_calibration_file),
      array("wheel.factors", "commanded left and right wheel speeds are multiplied by these (then clamped to +-1000): a robot whose wheels differ drives straight", c.wheel_factors, 0.5, 2),
      real("planner.agent_charge", "this robot's charge Q_i (thesis 100)", pl.agent_charge, 1e-9, 1e9),
      real("planner.mu1", "cell term coefficient mu1 (eq. 4-9)", pl.mu1, 0, 1e9),
      real("planner.mu2", "agent term coefficient mu2", pl.mu2, 0, 1e9),
      real("planner.mu3", "payload term coefficient mu3", pl.mu3, 0, 1e9),
      real("planner.distance_exponent", "k in |F| ~ 1/|r|^k (2 in physics)", pl.distance_exponent, 0, 8),
      real("planner.min_r2", "floor of |r|^2, cm^2 (thesis 1)", pl.min_r2, 1e-6, 1e6),
      real("planner.cell_force_clamp", "per-cell force component clamp (thesis 2); 0 disables", pl.cell_force_clamp, 0, 1e9),
      choice("charge.curve", "cell charge from occupancy (Fig. 10)", pl.charge.curve,
             {{"tent", ctl::ChargeCurve::kTent}, {"quadratic", ctl::ChargeCurve::kQuadratic}}),
      real("charge.q_max", "peak cell charge at p = 0.5; the thesis's swept 'cell charge' c is 2 q_max", pl.charge.q_max, 0, 1e9),
      boolean("charge.visit_gating", "no charge on cells visited more than the coverage count (eq. 4-11)", pl.charge.visit_gating),
      boolean("geodesic.enabled", "cells pull along the shortest path around walls the map knows, not the straight line (beyond the thesis; see control/README.md)", pl.geodesic.enabled),
      real("geodesic.block_cm", "side of the blocks the map is pooled into for the path search, cm", pl.geodesic.block_cm, 0.1, 100),
      real("geodesic.obstacle_p", "occupancy at or above which a cell is a wall for the path search", pl.geodesic.obstacle_p, 0.01, 1),
      integer("geodesic.inflate", "blocks a wall grows by, keeping paths clear of the robot's body", pl.geodesic.inflate, 0, 8),
      real("geodesic.lookahead_cm", "how far along its path a hidden cell's pull points, cm", pl.geodesic.lookahead_cm, 0, 1000),
      real("geodesic.peer_share", "share of its pull a block keeps when a peer is nearer to it (1: every robot pulled by every cell)", pl.geodesic.peer_share, 0, 1),
      real("geodesic.min_fill", "a block whose neighbourhood keeps less than this share of its unexplored charge does not pull while any block passes (0 = off)", pl.geodesic.min_fill, 0, 1),
      integer("geodesic.fill_radius", "blocks around a block that min_fill looks at (1: 3 x 3)", pl.geodesic.fill_radius, 0, 8),
      real("geodesic.goal_force", "pull toward this robot's frontier goal, shared out among the robots by path cost (0 = off)", pl.geodesic.goal_force, 0, 1e9),
      real("geodesic.sum_weight", "weight of the summed geodesic cell term beside the goal (0: the goal alone)", pl.geodesic.sum_weight, 0, 1e9),
      real("geodesic.goal_min_charge", "share of an unexplored block's charge a block needs to be a goal", pl.geodesic.goal_min_charge, 0, 1),
      real("geodesic.goal_turn_cm", "goal cost per radian between the heading and the path's first leg, cm", pl.geodesic.goal_turn_cm, 0, 1e4),
      real("geodesic.goal_spread_cm", "goals within this distance of one another robot takes are not this robot's, cm", pl.geodesic.goal_spread_cm, 0, 1e4),
      real("geodesic.switch_cm", "keep the straight-line sum unless a known wall lies within this distance along it, cm (0: the geodesic terms always)", pl.geodesic.switch_cm, 0, 1e4),
      real("geodesic.hold_s", "hysteresis of the switch: once a known wall blocked the straight pull, keep the frontier goal this long after the last step it blocked, mission s (0: choose afresh every step)", pl.geodesic.hold_s, 0, 3600),
      real("geodesic.release_cm", "hysteresis of the switch: while on the frontier goal, a known wall within this distance along the straight pull keeps it, cm (0: switch_cm; else at least switch_cm)", pl.geodesic.release_cm, 0, 1e4),
      real("geodesic.give_up_s", "give up a frontier goal area after this long on goals within give_up_radius_cm of one place, mission s (0: never)", pl.geodesic.give_up_s, 0, 3600),
      real("geodesic.give_up_radius_cm", "what counts as one goal area, and what a given-up area leaves out of this robot's goals, cm", pl.geodesic.give_up_radius_cm, 0.1, 1e4),
      real("geodesic.ban_s", "how long a given-up goal area stays out of this robot's goals, mission s", pl.geodesic.ban_s, 0.1, 1e5),
      boolean("geodesic.no_goal_sum", "with sum_weight 0: when no frontier goal is reachable on the known map, pull with the thesis's straight sum instead of nothing", pl.geodesic.no_goal_sum),
      array("avoidance.weights_left", "Braitenberg weights of ps0..ps7 on the left wheel (Table 1)", av.weights[0], -1e3, 1e3),
      array("avoidance.weights_right", "Braitenberg weights of ps0..ps7 on the right wheel", av.weights[1], -1e3, 1e3),
      integer("avoidance.base_left", "left wheel speed before the weighted sum, steps/s", av.base.left, -1000, 1000),
      integer("avoidance.base_right", "right wheel speed before the weighted sum, steps/s", av.base.right, -1000, 1000),
      integer("avoidance.clamp_min", "lowest wheel speed in avoidance, steps/s", av.clamp_min, -1000, 1000),
      integer("avoidance.clamp_max", "highest wheel speed in avoidance, steps/s", av.clamp_max, -1000, 1000),
      array("avoidance.thresholds", "IR reading above which ps0..ps7 see an obstacle; the default 235 is the Webots table's 3 cm value, not a measured robot: measure each robot's", av.thresholds, 0, 4096),
      array("avoidance.beta_cm", "hit distance from the robot centre per sensor, cm (eq. 2-9)", av.beta_cm, 0, 100),
      choice("avoidance.inputs", "sensors in the weighted sum", av.inputs,
             {{"over_threshold", ctl::BraitenbergInputs::kOverThreshold}, {"all", ctl::BraitenbergInputs::kAll}}),
      real("avoidance.release_ratio", "leave avoidance below this fraction of the thresholds (1 = thesis)", c.controller.release_ratio, 1e-6, 1),
      integer("avoidance.hold_steps", "steps to keep avoiding after the obstacle cleared (0 = thesis)", c.controller.avoid_hold_steps, 0, 1000),
      integer("avoidance.head_on_turn_speed", "front sensor triggered and the wheels within head_on_min_diff: turn on the spot at this speed, steps/s (0 = thesis: Table 1 cancels and drives on)", c.controller.escape_turn_speed, 0, 1000),
      integer("avoidance.head_on_min_diff", "wheel speed difference under which a front obstacle counts as head-on, steps/s", c.controller.escape_min_diff, 0, 2000),
      choice("heading.mode", "heading control", hd.mode,
             {{"bang_bang", ctl::HeadingMode::kBangBang}, {"proportional", ctl::HeadingMode::kProportional}}),
      integer("heading.cruise", "both wheels on heading, steps/s", hd.cruise, -1000, 1000),
      integer("heading.turn_outer", "outer wheel while turning (bang-bang), steps/s", hd.turn_outer, -1000, 1000),
      integer("heading.turn_inner", "inner wheel while turning (bang-bang), steps/s", hd.turn_inner, -1000, 1000),
      real("heading.tolerance_deg", "heading error under which the robot drives straight, degrees", hd.tolerance, 0, 180, ctl::kPi / 180),
      real("heading.spin_above_deg", "bang-bang: turn on the spot above this heading error, degrees (180 = never)", hd.spin_above, 0.001, 180, ctl::kPi / 180),
      integer("heading.spin_speed", "bang-bang: wheel speed of the turn on the spot, steps/s", hd.spin_speed, 0, 1000),
      real("heading.kp", "proportional gain, steps/s per rad", hd.kp, 0, 1e6),
      integer("heading.max_turn", "proportional: cap on the wheel difference term, steps/s", hd.max_turn, 0, 1000),
      boolean("heading.slow_when_off", "proportional: slow down by cos(error)", hd.slow_when_off),
      integer("heading.max_speed", "final clamp on each wheel, steps/s", hd.max_speed, 0, 1000),
      real("safety.max_pose_age_s", "stop when the own pose is older than this, mission s", c.controller.max_pose_age_s, 0.001, 60),
      boolean("safety.stop_without_map", "stop until the first map arrives (false: drive straight)", c.controller.stop_without_map),
      integer("grid.rows", "cells along x before the first map (arena width / cell)", c.controller.grid_rows, 1, 2048),
      integer("grid.cols", "cells along z before the first map", c.controller.grid_cols, 1, 2048),
      real("grid.cell_cm", "cell size before the first map, cm", c.controller.grid_cell_cm, 0.01, 100),
      boolean("stuck.enabled", "detect lack of progress and escape (false = thesis)", st.enabled),
      real("stuck.window_s", "window for new cells, mission s (0 off)", st.window_s, 0, 3600),
      integer("stuck.min_new_cells", "stuck when the own footprint covered fewer new cells in window_s (0 off)", st.min_new_cells, 0, 4194304),
      integer("stuck.footprint_half_cells", "own footprint half side, cells ((2h+1)^2 cells)", st.footprint_half_cells, 0, 64),
      real("stuck.displacement_window_s", "window for the net displacement, mission s (0 off)", st.displacement_window_s, 0, 3600),
      real("stuck.min_displacement_cm", "stuck when the robot moved less than this in displacement_window_s, cm (0 off)", st.min_displacement_cm, 0, 1000),
      real("stuck.avoid_window_s", "window for repeated avoidance, mission s (0 off)", st.avoid_window_s, 0, 3600),
      real("stuck.max_avoid_fraction", "stuck when avoiding more than this fraction of avoid_window_s ...", st.max_avoid_fraction, 0.001, 1),
      real("stuck.avoid_radius_cm", "... while staying within this radius, cm (0 off)", st.avoid_radius_cm, 0, 1000),
      choice("escape.kind", "escape behaviour", es.kind,
             {{"wall_follow", ctl::EscapeKind::kWallFollow}, {"random_walk", ctl::EscapeKind::kRandomWalk}}),
      integer("escape.speed", "escape cruise speed, steps/s", es.speed, 1, 1000),
      real("escape.min_duration_s", "wall following runs at least this long, mission s (doubled per repeat); random walk: shortest", es.min_duration_s, 0, 3600),
      real("escape.max_duration_s", "an escape ends by this time, mission s; random walk: longest", es.max_duration_s, 0.1, 3600),
      real("escape.exit_angle_deg", "wall following ends when the planner heading is within this of the travel direction, front clear, degrees", es.exit_angle, 0, 180, ctl::kPi / 180),
      real("escape.repeat_radius_cm", "stuck again this close to the last escape: other wall side, longer minimum, cm", es.repeat_radius_cm, 0, 1000),
      real("escape.follow_low_ratio", "wall following: side reading kept above this fraction of its threshold", es.follow_low_ratio, 0.01, 10),
      real("escape.follow_high_ratio", "wall following: side reading kept below this fraction of its threshold", es.follow_high_ratio, 0.01, 10),
      integer("escape.seed", "random walk: seed of the headings and durations", es.seed, 0, 4294967295L),
      real("detector.grey_threshold", "grey level above which a pixel is background, 0..1", dt.grey_threshold, 0, 1),
      integer("detector.min_bright_blob_px", "bright specks smaller than this are removed, px", dt.min_bright_blob_px, 0, 65025),
      integer("detector.min_dark_blob_px", "dark blobs smaller than this are dropped, px", dt.min_dark_blob_px, 0, 65025),
      boolean("detector.clear_border", "drop blobs touching the image border", dt.clear_border),
      real("detector.min_width_px", "a target must be wider than this, px", dt.min_width_px, 0, 255),
      real("detector.range_a", "range = a w^2 + b w + c (cm, w = blob width px)", dt.range_a, -1e6, 1e6),
      real("detector.range_b", "see range_a", dt.range_b, -1e6, 1e6),
      real("detector.range_c", "see range_a", dt.range_c, -1e6, 1e6),
      real("detector.lateral_a", "lateral cm = (centre_ref - centroid) * (a range + b)", dt.lateral_a, -1e6, 1e6),
      real("detector.lateral_b", "see lateral_a", dt.lateral_b, -1e6, 1e6),
      real("detector.centre_ref", "1-based pixel of the optical axis", dt.centre_ref, 0, 255),
      real("detector.radii_offset_cm", "robot + target radii added to the range, cm", dt.radii_offset_cm, 0, 100),
      choice("detector.horizontal", "image axis that runs across the scene", dt.horizontal,
             {{"columns", ctl::ImageHorizontal::kColumns}, {"rows", ctl::ImageHorizontal::kRows}}),
  };
}

std::string set_key(AgentConfig& cfg, const std::string& path, const std::string& value) {
  const auto keys = config_keys(cfg);
  const ConfigKey* k = find(keys, path);
  if (!k) return "unknown key '" + path + "'";
  const std::string e = k->set_text(value);
  return e.empty() ? e : path + ": " + e;
}

std::string apply_controller_preset(AgentConfig& cfg, const std::string& name) {
  auto p = ctl::controller_preset(name);
  if (!p) {
    std::string names;
    for (const auto& n : ctl::controller_preset_names()) names += (names.empty() ? "" : ", ") + n;
    return "unknown controller '" + name + "' (one of " + names + ")";
  }
  cfg.controller = *p;
  cfg.controller_name = name;
  return "";
}

std::vector<std::string> load_toml(AgentConfig& cfg, const std::string& text, const std::string& source,
                                   bool apply_controller) {
  std::vector<std::string> errors;
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    errors.push_back(source + ":" + std::to_string(e.source().begin.line) + ": TOML syntax error: " +
                     std::string(e.description()));
    return errors;
  }
  const auto keys = config_keys(cfg);
  auto at = [&](const toml::node& n) { return source + ":" + std::to_string(n.source().begin.line) + ": "; };
  const toml::node* named = doc["control"]["controller"].node();
  if (named != nullptr) {  // first: the other keys modify it
    std::string err;
    const std::string t = node_text(*named, "string", err);
    if (err.empty()) {
      AgentConfig scratch;
      err = apply_controller ? apply_controller_preset(cfg, t) : apply_controller_preset(scratch, t);
    }
    if (!err.empty()) errors.push_back(at(*named) + "control.controller: " + err);
  }
  for (const auto& [section, node] : doc) {
    const std::string sec(section.str());
    const auto* table = node.as_table();
    if (!table) {
      errors.push_back(at(node) + "unknown key '" + sec + "' (settings live in sections such as [robot])");
      continue;
    }
    for (const auto& [name, value] : *table) {
      const std::string path = sec + "." + std::string(name.str());
      if (path == "control.controller") continue;  // applied above
      const ConfigKey* k = find(keys, path);
      if (!k) {
        errors.push_back(at(value) + "unknown key '" + path + "'");
        continue;
      }
      std::string err;
      const std::string t = node_text(value, k->type, err);
      if (err.empty()) err = k->set_text(t);
      if (!err.empty()) errors.push_back(at(value) + path + ": " + err);
    }
  }
  return errors;
}

std::vector<std::string> load_toml_file(AgentConfig& cfg, const std::string& path, bool apply_controller) {
  std::ifstream f(path);
  if (!f) return {"cannot read config file " + path};
  std::stringstream ss;
  ss << f.rdbuf();
  return load_toml(cfg, ss.str(), path, apply_controller);
}

std::string changed_settings(AgentConfig& cfg) {
  AgentConfig fresh;
  apply_controller_preset(fresh, cfg.controller_name);
  const auto mine = config_keys(cfg);
  const auto base = config_keys(fresh);
  std::string out;
  for (std::size_t i = 0; i < mine.size(); ++i) {
    const std::string v = mine[i].show();
    if (v != base[i].show()) out += (out.empty() ? "" : ", ") + mine[i].path + " = " + v;
  }
  return out;
}

std::vector<std::string> apply_environment(AgentConfig& cfg) {
  std::vector<std::string> errors;
  if (const char* s = std::getenv("MAS_TIME_SCALE"); s && *s) {
    double v;
    if (!parse_double(s, v) || v <= 0) errors.push_back(std::string("MAS_TIME_SCALE='") + s + "' is not a positive number");
    else cfg.time_scale = v;
  }
  if (const char* s = std::getenv("MAS_TIME_ORIGIN"); s && *s) {
    double v;
    if (!parse_double(s, v)) errors.push_back(std::string("MAS_TIME_ORIGIN='") + s + "' is not a number");
    else cfg.time_origin = v;
  }
  return errors;
}

std::vector<std::string> validate(const AgentConfig& cfg) {
  std::vector<std::string> e;
  if (cfg.device.empty()) e.push_back("robot.device: no serial device given (--device or [robot] device)");
  const std::string& p = cfg.bus_prefix;
  if (p.empty() || p.front() == '/' || p.back() == '/' || p.find_first_of("*$?# ") != std::string::npos)
    e.push_back("bus.prefix: '" + p + "' is not a usable key prefix (no leading/trailing '/', no wildcards)");
  if (cfg.zenoh_mode != "client" && cfg.zenoh_mode != "peer")
    e.push_back("bus.mode: expected client or peer, got '" + cfg.zenoh_mode + "'");
  if (cfg.zenoh_config.empty() && cfg.connect.empty() && cfg.listen.empty())
    e.push_back("bus: give bus.connect, bus.listen or bus.zenoh_config (multicast scouting is off)");
  if (cfg.backoff_max_ms < cfg.backoff_min_ms) e.push_back("link.backoff_max_ms is below link.backoff_min_ms");
  const int z = cfg.camera_zoom;
  if (z != 1 && z != 2 && z != 4 && z != 8) e.push_back("camera.zoom: expected 1, 2, 4 or 8, got " + std::to_string(z));
  if (cfg.camera_width * z > 640 || cfg.camera_height * z > 480)
    e.push_back("camera: width*zoom and height*zoom must fit the 640x480 sensor");
  if (cfg.camera_width * cfg.camera_height * (cfg.camera_grey ? 1 : 2) > 3456)
    e.push_back("camera: image over 3456 bytes (the firmware's buffer); reduce width, height or use grey");
  const double period_ms = 1000.0 / cfg.rate_hz;
  if (cfg.stream_budget_bps > 0 && cfg.stream_budget_bps < 1000)
    e.push_back("link.stream_budget_bps must be 0 (measured) or 1000 or more bytes per second");
  if (cfg.stream_rate_hz > 0 && cfg.stream_rate_hz < 20)
    e.push_back("link.stream_rate_hz must be 0 (poll) or 20..100");
  // The speeds feed our firmware's watchdog once a step (streaming): a shorter watchdog stops the
  // robot between steps, a jerky robot with nothing said.
  if (cfg.watchdog_ms > 0 && cfg.watchdog_ms < period_ms * 2)
    e.push_back("link.watchdog_ms (" + std::to_string(cfg.watchdog_ms) + ") is under two control periods (" +
                std::to_string(static_cast<int>(period_ms * 2)) + " ms at control.rate_hz): the robot would stop "
                "between steps; raise it or control.rate_hz");
  if (cfg.camera && cfg.max_prox_gap_ms > period_ms * 4)
    e.push_back("link.max_prox_gap_ms is more than four control periods: proximity would go stale");
  if (auto m = control::validate(cfg.controller); !m.empty()) e.push_back("controller: " + m);
  if (auto m = control::validate(cfg.detector); !m.empty()) e.push_back("detector: " + m);
  return e;
}

std::string to_toml(AgentConfig& cfg) {
  std::string out, section;
  for (const auto& k : config_keys(cfg)) {
    const auto dot = k.path.find('.');
    const std::string sec = k.path.substr(0, dot);
    if (sec != section) {
      out += (section.empty() ? "" : "\n") + std::string("[") + sec + "]\n";
      section = sec;
    }
    out += "# " + k.help + "; " + k.type + "\n";
    out += k.path.substr(dot + 1) + " = " + k.show() + "\n";
  }
  return out;
}

}  // namespace agent_host::app
