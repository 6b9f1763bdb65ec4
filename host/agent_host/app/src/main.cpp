// agent_host entry point: parse the configuration, install SIGINT/SIGTERM handlers that stop
// the robot cleanly (a second signal kills at once), run the agent.
#include <signal.h>

#include <atomic>
#include <iostream>
#include <memory>

#include "agent.hpp"
#include "agent_host/bus/session.hpp"
#include "cli.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

}  // namespace

int main(int argc, char** argv) {
  using namespace agent_host::app;
  CommandLine cl = parse_command_line(argc, argv);
  if (!cl.output.empty()) std::cout << cl.output << std::flush;
  for (const auto& e : cl.errors) std::cerr << "agent_host: " << e << "\n";
  if (cl.exit_now) return cl.exit_code;
  if (!cl.config.zenoh_config.empty()) {
    // Before the robot link: a bad Zenoh config is a start-up error, not one found after
    // seconds of connecting to the robot.
    try {
      agent::bus::Session::check_config_file(cl.config.zenoh_config);
    } catch (const std::exception& e) {
      std::cerr << "agent_host " << cl.config.robot_id << ": bus.zenoh_config: " << e.what() << "\n";
      return kExitUsage;
    }
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;  // the first signal asks for a clean stop, a second one kills
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);

  std::unique_ptr<Agent> agent;
  try {
    agent = std::make_unique<Agent>(cl.config);
  } catch (const std::invalid_argument& e) {  // e.g. a malformed MAS_CLOCK_SKEW_S
    std::cerr << "agent_host: " << e.what() << "\n";
    return kExitUsage;
  }
  // A signal while it still waits for the robot is a clean stop: nothing was commanded.
  if (!agent->start(g_stop)) return g_stop.load() ? kExitOk : kExitRuntime;
  return agent->run(g_stop);
}
