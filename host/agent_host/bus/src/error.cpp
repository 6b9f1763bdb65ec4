// Turning shim result codes into exceptions (construction paths) and reading the shim's
// per-thread message.
#include "agent_host/bus/error.hpp"

#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

std::string last_error() { return zshim_last_error(); }

int check(int code, const char* what) {
  if (code < 0) throw Error(code, std::string(what) + ": " + zshim_last_error());
  return code;
}

}  // namespace agent::bus
