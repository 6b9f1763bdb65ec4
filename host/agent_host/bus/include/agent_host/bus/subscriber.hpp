// A callback subscriber (move-only). The callback runs on zenoh's threads; destruction (or
// reset) undeclares and waits for callbacks in flight, so captured state may die right after.
// Do not destroy a Subscriber from inside its own callback.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "agent_host/bus/bytes.hpp"
#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

class Session;

// One received sample; key and payload are valid only during the callback.
struct Sample {
  std::string_view key;
  Bytes payload;
};

using SampleHandler = std::function<void(const Sample&)>;

class Subscriber {
 public:
  Subscriber() = default;
  Subscriber(Subscriber&& other) noexcept;
  Subscriber& operator=(Subscriber&& other) noexcept;
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;
  ~Subscriber();

  // Exceptions thrown by the handler are caught (they must not cross into the shim) and counted.
  std::uint64_t handler_errors() const noexcept;
  const std::string& key() const noexcept { return key_; }
  bool valid() const noexcept { return handle_ != nullptr; }
  void reset() noexcept;

  struct State {
    SampleHandler handler;
    std::atomic<std::uint64_t> errors{0};
  };

 private:
  friend class Session;
  Subscriber(zshim_subscriber* handle, std::unique_ptr<State> state, std::string key)
      : handle_(handle), state_(std::move(state)), key_(std::move(key)) {}
  zshim_subscriber* handle_ = nullptr;
  std::unique_ptr<State> state_;  // heap: its address is the callback context, stable across moves
  std::string key_;
};

}  // namespace agent::bus
