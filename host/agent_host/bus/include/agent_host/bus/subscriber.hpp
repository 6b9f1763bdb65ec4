// A callback subscriber (move-only, see CallbackHandle). The callback runs on zenoh's threads;
// destruction (or reset) undeclares and waits for callbacks in flight.
#pragma once

#include <functional>
#include <string_view>

#include "agent_host/bus/bytes.hpp"
#include "agent_host/bus/callback_handle.hpp"
#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

// One received sample; key and payload are valid only during the callback.
struct Sample {
  std::string_view key;
  Bytes payload;
};

using SampleHandler = std::function<void(const Sample&)>;

using Subscriber = CallbackHandle<zshim_subscriber, SampleHandler, &zshim_subscriber_undeclare>;

}  // namespace agent::bus
