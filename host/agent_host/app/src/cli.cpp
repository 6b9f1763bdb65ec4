// CLI11 front end of the configuration table: every key becomes --section.key, with the
// launcher's short aliases; values are applied after the config file so the command line wins.
#include "cli.hpp"

#include <CLI/CLI.hpp>

#include <map>
#include <optional>
#include <sstream>

namespace agent_host::app {
namespace {

std::string group_of(const std::string& path) { return "Configuration [" + path.substr(0, path.find('.')) + "]"; }

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

}  // namespace

CommandLine parse_command_line(int argc, const char* const* argv) {
  CommandLine out;
  CLI::App app{
      "agent_host: the per-robot controller of the e-puck multi-robot exploration system.\n"
      "Drives one e-puck over its serial link (RFCOMM tty or HIL pty) with the thesis's hybrid\n"
      "controller and talks to the other processes over Zenoh (protocol/bus.md).\n"
      "Settings come from defaults < --config FILE < MAS_TIME_SCALE/MAS_TIME_ORIGIN < flags;\n"
      "every setting is a flag --section.key (e.g. --planner.mu1 0.5, --avoidance.thresholds\n"
      "300,300,300,300,300,300,300,300). Exit status: 0 clean stop, 1 runtime failure\n"
      "(device cannot be opened, bus unreachable), 2 bad command line or configuration.",
      "agent_host"};
  app.set_help_flag("-h,--help", "print this help and exit");
  app.get_formatter()->column_width(34);

  std::string config_file;
  app.add_option("-c,--config", config_file, "TOML configuration file (see config/agent.example.toml)")->type_name("FILE");
  app.add_flag("--print-config", out.print_config, "print the effective configuration as TOML and exit");

  // Aliases used by the mission launcher and by hand.
  std::map<std::string, std::string> alias;  // key path -> value
  std::string robot_id, device, zenoh_config, prefix, rate, time_scale, camera_rate, agent_charge,
      cell_charge, exponent, mu1, mu2, mu3, heading_mode;
  std::vector<std::string> connect, listen;
  std::string controller;
  bool camera = false, no_camera = false;
  const char* g = "Common";
  app.add_option("--controller,--control.controller", controller,
                 "named controller configuration: default or thesis (= control.controller; applied before "
                 "the file's and the command line's other keys)")->type_name("NAME")->group(g);
  app.add_option("--robot-id", robot_id, "robot id (= robot.id)")->type_name("ID")->group(g);
  app.add_option("--device", device, "serial device (= robot.device)")->type_name("PATH")->group(g);
  app.add_option("--zenoh-config", zenoh_config, "Zenoh JSON5 config file (= bus.zenoh_config)")->type_name("FILE")->group(g);
  app.add_option("--connect", connect, "Zenoh endpoint to connect to; repeatable (= bus.connect)")->type_name("ENDPOINT")->group(g);
  app.add_option("--listen", listen, "Zenoh endpoint to listen on; repeatable (= bus.listen)")->type_name("ENDPOINT")->group(g);
  app.add_option("--prefix,--bus-prefix", prefix, "bus key prefix (= bus.prefix)")->type_name("PREFIX")->group(g);
  app.add_option("--rate", rate, "control rate, Hz of mission time (= control.rate_hz)")->type_name("NUM")->group(g);
  app.add_option("--time-scale", time_scale, "mission seconds per wall second (= control.time_scale)")->type_name("NUM")->group(g);
  app.add_flag("--camera", camera, "fetch images (= camera.enabled true)")->group(g);
  app.add_flag("--no-camera", no_camera, "no images (= camera.enabled false)")->group(g);
  app.add_option("--camera-rate", camera_rate, "images per mission second, 0 = link-limited (= camera.rate_hz)")->type_name("NUM")->group(g);
  app.add_option("--agent-charge", agent_charge, "agent charge Q_i (= planner.agent_charge)")->type_name("NUM")->group(g);
  app.add_option("--cell-charge", cell_charge, "the thesis's swept cell charge c; sets charge.q_max = c/2")->type_name("NUM")->group(g);
  app.add_option("--exponent", exponent, "distance exponent (= planner.distance_exponent)")->type_name("NUM")->group(g);
  app.add_option("--mu1", mu1, "= planner.mu1")->type_name("NUM")->group(g);
  app.add_option("--mu2", mu2, "= planner.mu2")->type_name("NUM")->group(g);
  app.add_option("--mu3", mu3, "= planner.mu3")->type_name("NUM")->group(g);
  app.add_option("--heading-mode", heading_mode, "bang_bang or proportional (= heading.mode)")->type_name("MODE")->group(g);

  // One flag per configuration key; help shows type, range and default.
  AgentConfig defaults;
  std::map<std::string, std::optional<std::string>> values;
  for (const auto& k : config_keys(defaults)) {
    if (k.path == "control.controller") continue;  // --controller above
    auto& slot = values[k.path];
    app.add_option_function<std::string>("--" + k.path, [&slot](const std::string& v) { slot = v; },
                                         k.help + "; " + k.type + ", default " + k.show())
        ->type_name(k.type == "int" ? "INT" : k.type == "float" ? "FLOAT" : k.type == "bool" ? "BOOL"
                    : k.type == "string" ? "TEXT" : "LIST")
        ->group(group_of(k.path));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    out.output = app.help();
    out.exit_now = true;
    return out;
  } catch (const CLI::ParseError& e) {
    out.errors.push_back(std::string(e.what()) + " (see --help)");
    out.exit_now = true;
    out.exit_code = 2;
    return out;
  }

  AgentConfig& cfg = out.config;
  if (!controller.empty())
    if (std::string e = apply_controller_preset(cfg, controller); !e.empty()) out.errors.push_back("--controller: " + e);
  if (!config_file.empty())
    for (auto& e : load_toml_file(cfg, config_file, controller.empty())) out.errors.push_back(e);
  for (auto& e : apply_environment(cfg)) out.errors.push_back(e);

  auto set = [&](const std::string& path, const std::string& v, const char* flag) {
    if (v.empty()) return;
    const std::string e = set_key(cfg, path, v);
    if (!e.empty()) out.errors.push_back(std::string(flag) + ": " + e);
  };
  for (const auto& [path, v] : values)
    if (v) set(path, *v, ("--" + path).c_str());
  set("robot.id", robot_id, "--robot-id");
  set("robot.device", device, "--device");
  set("bus.zenoh_config", zenoh_config, "--zenoh-config");
  if (!connect.empty()) set("bus.connect", join(connect), "--connect");
  if (!listen.empty()) set("bus.listen", join(listen), "--listen");
  set("bus.prefix", prefix, "--prefix");
  set("control.rate_hz", rate, "--rate");
  set("control.time_scale", time_scale, "--time-scale");
  if (camera && no_camera) out.errors.push_back("--camera and --no-camera together");
  if (camera) set("camera.enabled", "true", "--camera");
  if (no_camera) set("camera.enabled", "false", "--no-camera");
  set("camera.rate_hz", camera_rate, "--camera-rate");
  set("planner.agent_charge", agent_charge, "--agent-charge");
  if (!cell_charge.empty()) {
    char* end = nullptr;
    const double c = std::strtod(cell_charge.c_str(), &end);
    if (*end != '\0') out.errors.push_back("--cell-charge: expected a number, got '" + cell_charge + "'");
    else set("charge.q_max", std::to_string(c / 2.0), "--cell-charge");
  }
  set("planner.distance_exponent", exponent, "--exponent");
  set("planner.mu1", mu1, "--mu1");
  set("planner.mu2", mu2, "--mu2");
  set("planner.mu3", mu3, "--mu3");
  set("heading.mode", heading_mode, "--heading-mode");
  // A Zenoh config file holds its own endpoints (and TLS identity): the built-in default
  // connect endpoint must not replace them; an explicit --connect / bus.connect still does.
  if (!cfg.zenoh_config.empty() && connect.empty() && cfg.connect == AgentConfig{}.connect) cfg.connect.clear();

  if (out.errors.empty())
    for (auto& e : validate(cfg))
      if (!(out.print_config && e.rfind("robot.device", 0) == 0)) out.errors.push_back(e);
  if (!out.errors.empty()) {
    out.exit_now = true;
    out.exit_code = 2;
  } else if (out.print_config) {
    out.output = to_toml(cfg);
    out.exit_now = true;
  }
  return out;
}

}  // namespace agent_host::app
