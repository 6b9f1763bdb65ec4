// Publisher: RAII over zshim_publisher.
#include "agent_host/bus/publisher.hpp"

#include <utility>

#include "agent_host/bus/error.hpp"

namespace agent::bus {

Publisher::Publisher(Publisher&& other) noexcept
    : handle_(std::exchange(other.handle_, nullptr)), key_(std::move(other.key_)) {}

Publisher& Publisher::operator=(Publisher&& other) noexcept {
  if (this != &other) {
    reset();
    handle_ = std::exchange(other.handle_, nullptr);
    key_ = std::move(other.key_);
  }
  return *this;
}

Publisher::~Publisher() { reset(); }

void Publisher::reset() noexcept {
  if (handle_) zshim_publisher_undeclare(std::exchange(handle_, nullptr));
}

int Publisher::put(Bytes payload) const noexcept {
  return zshim_publisher_put(handle_, payload.data, payload.size);
}

bool Publisher::has_subscribers() const {
  return check(zshim_publisher_matching(handle_), "matching status") == 1;
}

}  // namespace agent::bus
