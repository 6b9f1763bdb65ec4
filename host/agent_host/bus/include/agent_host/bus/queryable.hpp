// Serving queries (Queryable, move-only, callback on zenoh's threads, safe destruction as for
// Subscriber) and the replies a get collects.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "agent_host/bus/bytes.hpp"
#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

class Session;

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

class Queryable {
 public:
  Queryable() = default;
  Queryable(Queryable&& other) noexcept;
  Queryable& operator=(Queryable&& other) noexcept;
  Queryable(const Queryable&) = delete;
  Queryable& operator=(const Queryable&) = delete;
  ~Queryable();

  std::uint64_t handler_errors() const noexcept;
  const std::string& key() const noexcept { return key_; }
  bool valid() const noexcept { return handle_ != nullptr; }
  void reset() noexcept;

  struct State {
    QueryHandler handler;
    std::atomic<std::uint64_t> errors{0};
  };

 private:
  friend class Session;
  Queryable(zshim_queryable* handle, std::unique_ptr<State> state, std::string key)
      : handle_(handle), state_(std::move(state)), key_(std::move(key)) {}
  zshim_queryable* handle_ = nullptr;
  std::unique_ptr<State> state_;
  std::string key_;
};

}  // namespace agent::bus
