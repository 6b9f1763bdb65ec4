// Queryable and Query: RAII over zshim_queryable (same drain-then-free order as Subscriber)
// and replies from inside the callback.
#include "agent_host/bus/queryable.hpp"

#include <utility>

namespace agent::bus {

Queryable::Queryable(Queryable&& other) noexcept
    : handle_(std::exchange(other.handle_, nullptr)),
      state_(std::move(other.state_)),
      key_(std::move(other.key_)) {}

Queryable& Queryable::operator=(Queryable&& other) noexcept {
  if (this != &other) {
    reset();
    handle_ = std::exchange(other.handle_, nullptr);
    state_ = std::move(other.state_);
    key_ = std::move(other.key_);
  }
  return *this;
}

Queryable::~Queryable() { reset(); }

void Queryable::reset() noexcept {
  if (handle_) zshim_queryable_undeclare(std::exchange(handle_, nullptr));
  state_.reset();
}

std::uint64_t Queryable::handler_errors() const noexcept {
  return state_ ? state_->errors.load(std::memory_order_relaxed) : 0;
}

int Query::reply(Bytes data) const noexcept { return zshim_query_reply(q_, nullptr, data.data, data.size); }

int Query::reply(const std::string& reply_key, Bytes data) const noexcept {
  return zshim_query_reply(q_, reply_key.c_str(), data.data, data.size);
}

int Query::reply_error(Bytes data) const noexcept { return zshim_query_reply_err(q_, data.data, data.size); }

}  // namespace agent::bus
