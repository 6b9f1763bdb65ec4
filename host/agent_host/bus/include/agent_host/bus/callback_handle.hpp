// Move-only ownership of a shim handle that calls back into a heap-held handler (Subscriber,
// Queryable). Undeclaring (destruction, reset, move-assignment) stops the shim and drains the
// callbacks in flight before the handler state is freed, so captured state may die right
// after. Do not destroy one from inside its own callback.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

namespace agent::bus {

class Session;

template <typename Handle, typename Handler, int (*Undeclare)(Handle*)>
class CallbackHandle {
 public:
  // The callback context: its address is given to the shim, stable across moves.
  struct State {
    Handler handler;
    std::atomic<std::uint64_t> errors{0};  // exceptions the handler threw (caught, counted)
  };

  CallbackHandle() = default;
  CallbackHandle(CallbackHandle&& other) noexcept
      : handle_(std::exchange(other.handle_, nullptr)),
        state_(std::move(other.state_)),
        key_(std::move(other.key_)) {}
  CallbackHandle& operator=(CallbackHandle&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, nullptr);
      state_ = std::move(other.state_);
      key_ = std::move(other.key_);
    }
    return *this;
  }
  CallbackHandle(const CallbackHandle&) = delete;
  CallbackHandle& operator=(const CallbackHandle&) = delete;
  ~CallbackHandle() { reset(); }

  // Exceptions thrown by the handler are caught (they must not cross into the shim) and counted.
  std::uint64_t handler_errors() const noexcept {
    return state_ ? state_->errors.load(std::memory_order_relaxed) : 0;
  }
  const std::string& key() const noexcept { return key_; }
  bool valid() const noexcept { return handle_ != nullptr; }

  void reset() noexcept {
    // Order matters: the shim stops and drains callbacks first, then the handler may die.
    if (handle_) Undeclare(std::exchange(handle_, nullptr));
    state_.reset();
  }

 private:
  friend class Session;
  CallbackHandle(Handle* handle, std::unique_ptr<State> state, std::string key)
      : handle_(handle), state_(std::move(state)), key_(std::move(key)) {}
  Handle* handle_ = nullptr;
  std::unique_ptr<State> state_;
  std::string key_;
};

}  // namespace agent::bus
