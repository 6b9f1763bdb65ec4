// Errors of the bus binding: an exception type carrying the shim's code and message, thrown
// where objects are made (sessions, declarations, queries); hot paths return codes instead.
#pragma once

#include <stdexcept>
#include <string>

namespace agent::bus {

class Error : public std::runtime_error {
 public:
  Error(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  // One of the ZSHIM_E_* codes of zenoh_shim.h (negative).
  int code() const noexcept { return code_; }

 private:
  int code_;
};

// Message of the last failed shim call on this thread (see zshim_last_error).
std::string last_error();

// Throws Error(code, "<what>: <shim message>") when code is negative, else returns code.
int check(int code, const char* what);

}  // namespace agent::bus
