// Unwraps the e-puck's 16-bit step counters (they wrap at +-32768) into 64-bit totals.
#pragma once

#include <cstdint>

namespace agent::link {

// Invariant: between two updates the wheel moved fewer than 32768 steps (at most 1000 steps/s,
// so any poll interval under 32 s is safe).
class StepCounter {
 public:
  // Feeds one raw reading; returns the total since the first reading (0 at the first one).
  int64_t update(int16_t raw) {
    if (!started_) {
      started_ = true;
      last_ = raw;
      return total_;
    }
    const auto delta = static_cast<int16_t>(static_cast<uint16_t>(raw) - static_cast<uint16_t>(last_));
    total_ += delta;
    last_ = raw;
    return total_;
  }
  // The next reading starts a new segment (after a reconnect or a robot reboot); the total
  // carries on from where it was.
  void rebase() { started_ = false; }
  int64_t total() const { return total_; }
  // Signed difference the next reading would add, without applying it.
  int16_t peek_delta(int16_t raw) const {
    return started_ ? static_cast<int16_t>(static_cast<uint16_t>(raw) - static_cast<uint16_t>(last_)) : 0;
  }

 private:
  bool started_ = false;
  int16_t last_ = 0;
  int64_t total_ = 0;
};

}  // namespace agent::link
