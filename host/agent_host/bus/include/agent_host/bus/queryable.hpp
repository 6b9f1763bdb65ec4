// Serving queries (Queryable: move-only, callback on zenoh's threads, safe destruction, see
// CallbackHandle) and the replies a get collects.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "agent_host/bus/bytes.hpp"
#include "agent_host/bus/callback_handle.hpp"
#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

// A query being served; valid only inside the queryable's callback.
class Query {
 public:
  Query(const zshim_query* q, std::string_view key, std::string_view parameters, Bytes payload)
      : q_(q), key_(key), parameters_(parameters), payload_(payload) {}
  std::string_view key() const noexcept { return key_; }
  std::string_view parameters() const noexcept { return parameters_; }
  // Empty when the query carries no payload.
  Bytes payload() const noexcept { return payload_; }
  // Reply on the query's key expression, or on reply_key (must intersect it). Return ZSHIM codes.
  int reply(Bytes data) const noexcept;
  int reply(const std::string& reply_key, Bytes data) const noexcept;
  int reply_error(Bytes data) const noexcept;

 private:
  const zshim_query* q_;
  std::string_view key_, parameters_;
  Bytes payload_;
};

using QueryHandler = std::function<void(const Query&)>;

// One reply received by Session::get; is_error marks a queryable's error reply (key empty).
struct Reply {
  std::string key;
  std::vector<std::uint8_t> payload;
  bool is_error = false;
};

using ReplyHandler = std::function<void(std::string_view key, Bytes payload, bool is_error)>;

using Queryable = CallbackHandle<zshim_queryable, QueryHandler, &zshim_queryable_undeclare>;

}  // namespace agent::bus
