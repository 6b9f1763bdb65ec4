// Subscriber: RAII over zshim_subscriber. Undeclaring waits for callbacks in flight (inside
// the shim) before the handler state is freed.
#include "agent_host/bus/subscriber.hpp"

#include <utility>

namespace agent::bus {

Subscriber::Subscriber(Subscriber&& other) noexcept
    : handle_(std::exchange(other.handle_, nullptr)),
      state_(std::move(other.state_)),
      key_(std::move(other.key_)) {}

Subscriber& Subscriber::operator=(Subscriber&& other) noexcept {
  if (this != &other) {
    reset();
    handle_ = std::exchange(other.handle_, nullptr);
    state_ = std::move(other.state_);
    key_ = std::move(other.key_);
  }
  return *this;
}

Subscriber::~Subscriber() { reset(); }

void Subscriber::reset() noexcept {
  // Order matters: the shim stops and drains callbacks first, then the handler may die.
  if (handle_) zshim_subscriber_undeclare(std::exchange(handle_, nullptr));
  state_.reset();
}

std::uint64_t Subscriber::handler_errors() const noexcept {
  return state_ ? state_->errors.load(std::memory_order_relaxed) : 0;
}

}  // namespace agent::bus
