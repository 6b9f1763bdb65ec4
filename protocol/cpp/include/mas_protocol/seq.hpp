// Receiver side of the bus's sequence numbers (protocol/bus.md "Epochs and sequence numbers"):
// the state of one sender, so that a restarted sender (a new epoch) is taken as new, duplicates
// are dropped, lost messages are counted as gaps, and a forged far jump cannot freeze the
// receiver. The same rule as protocol/python/mas_protocol/seq.py.
#pragma once

#include <cstdint>
#include <optional>

namespace mas::bus {

struct SeqVerdict {
  bool accept = false;
  const char* reason = "";  // when rejected: "duplicate" (at or behind the last) or "seq_jump"
  std::uint32_t gap = 0;    // messages missing just before this accepted one
  bool restart = false;     // a new epoch: the sender restarted (its state was reset)
  bool resync = false;      // accepted after resync_after consistent far-jumped messages
};

// Rule, in order: the first message, and the first of a new epoch, is accepted (the latter
// counts a restart). Within an epoch, a step of 1..max_jump is accepted and counts step - 1
// gaps; a step of 0 or backwards is a duplicate; a larger forward step is a seq_jump. Both are
// rejected, but resync_after consecutive rejected messages that follow one another by
// 1..max_jump re-anchor the sender at the last of them (accepted, a resync, no gap counted).
// Not thread-safe: callers hold their own lock.
class SeqTracker {
 public:
  static constexpr std::uint32_t kMaxJump = 1000;
  static constexpr int kResyncAfter = 3;

  explicit SeqTracker(std::uint32_t max_jump = kMaxJump, int resync_after = kResyncAfter);
  SeqVerdict check(std::uint32_t epoch, std::uint32_t seq);

  std::optional<std::uint32_t> epoch() const { return epoch_; }
  std::uint32_t last() const { return last_; }
  std::uint64_t accepted = 0, gaps = 0, duplicates = 0, jumps = 0, restarts = 0, resyncs = 0;

 private:
  std::uint32_t max_jump_;
  int resync_after_;
  std::optional<std::uint32_t> epoch_;
  std::uint32_t last_ = 0;
  std::optional<std::uint32_t> cand_;
  int chain_ = 0;
};

}  // namespace mas::bus
