// A declared publisher on one key expression with fixed QoS (move-only; undeclared on
// destruction). put() is the hot path: it returns a ZSHIM code and never throws.
#pragma once

#include <string>

#include "agent_host/bus/bytes.hpp"
#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

class Session;

class Publisher {
 public:
  Publisher() = default;
  Publisher(Publisher&& other) noexcept;
  Publisher& operator=(Publisher&& other) noexcept;
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;
  ~Publisher();

  // ZSHIM_OK or a negative code (message in last_error()).
  int put(Bytes payload) const noexcept;
  // True when at least one subscriber matches the key (anywhere on the bus).
  bool has_subscribers() const;
  const std::string& key() const noexcept { return key_; }
  bool valid() const noexcept { return handle_ != nullptr; }
  void reset() noexcept;

 private:
  friend class Session;
  Publisher(zshim_publisher* handle, std::string key) : handle_(handle), key_(std::move(key)) {}
  zshim_publisher* handle_ = nullptr;
  std::string key_;
};

}  // namespace agent::bus
