// Helpers shared by the configuration tests.
#pragma once

#include <string>
#include <vector>

namespace config_testing {

// Error lines joined one per line, for substring checks and readable failure output.
inline std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

}  // namespace config_testing
