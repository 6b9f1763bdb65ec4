// Command line of the agent host (CLI11): --config FILE, one --section.key flag per
// configuration key, and short aliases for what the mission launcher passes.
#pragma once

#include <string>
#include <vector>

#include "config.hpp"

namespace agent_host::app {

struct CommandLine {
  AgentConfig config;
  bool print_config = false;  // --print-config: print the effective TOML and exit
  bool exit_now = false;      // --help, --print-config or an error: exit with exit_code
  int exit_code = 0;
  std::string output;         // help text or the printed configuration (stdout)
  std::vector<std::string> errors;  // bad options or configuration (stderr, exit code 2)
};

// Precedence: built-in defaults < config file < environment (MAS_TIME_SCALE, MAS_TIME_ORIGIN)
// < command line. Never throws; never exits the process.
CommandLine parse_command_line(int argc, const char* const* argv);

}  // namespace agent_host::app
