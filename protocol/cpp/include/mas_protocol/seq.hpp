// Receiver side of the bus's sequence numbers (protocol/bus.md "Epochs and sequence numbers"):
// the state of one sender, so that a restarted sender (a new epoch) is taken as new, duplicates
// are dropped, lost messages are counted as gaps, and neither a forged far jump nor a forged
// epoch can freeze the receiver. The same rule as protocol/python/mas_protocol/seq.py.
#pragma once

#include <cstdint>
#include <optional>

namespace mas::bus {

struct SeqVerdict {
  bool accept = false;
  // when rejected: "duplicate" (at or behind the last), "seq_jump", "epoch_conflict" (another
  // epoch while the current one is live) or "stale_epoch" (the epoch it took over from)
  const char* reason = "";
  std::uint32_t gap = 0;    // messages missing just before this accepted one
  bool restart = false;     // a new epoch took over: the sender restarted (its state was reset)
  bool resync = false;      // accepted after resync_after consistent far-jumped messages
  bool reclaim = false;     // the epoch a takeover had replaced came back: the takeover is undone
};

// Rule, in order: the first message is accepted. A message of another epoch takes over (a
// restart: the sequence state is reset) unless the current epoch is live, i.e. had a message
// accepted less than takeover_s ago on the caller's clock (then "epoch_conflict", or
// "stale_epoch" for the epoch it took over from); check() without a time takes over at once.
// The epoch a takeover replaced comes back with its sequence state (a reclaim) while the new
// one has had fewer than resync_after messages accepted, so one forged epoch costs the real
// sender nothing. Within an epoch, a step of 1..max_jump is accepted and counts step - 1 gaps;
// a step of 0 or backwards is a duplicate; a larger forward step is a seq_jump. Both are
// rejected, but resync_after consecutive rejected messages that follow one another by
// 1..max_jump re-anchor the sender at the last of them (accepted, a resync, no gap counted).
// Not thread-safe: callers hold their own lock.
class SeqTracker {
 public:
  static constexpr std::uint32_t kMaxJump = 1000;
  static constexpr int kResyncAfter = 3;
  static constexpr double kTakeoverS = 1.0;

  explicit SeqTracker(std::uint32_t max_jump = kMaxJump, int resync_after = kResyncAfter,
                      double takeover_s = kTakeoverS);
  // Without a time: any other epoch takes over at once (no liveness rule).
  SeqVerdict check(std::uint32_t epoch, std::uint32_t seq);
  // now_s: the receiver's clock (mission s), the same clock on every call.
  SeqVerdict check(std::uint32_t epoch, std::uint32_t seq, double now_s);

  std::optional<std::uint32_t> epoch() const { return epoch_; }
  std::uint32_t last() const { return last_; }
  std::uint64_t accepted = 0, gaps = 0, duplicates = 0, jumps = 0, restarts = 0, resyncs = 0;
  std::uint64_t conflicts = 0, stale = 0, reclaims = 0;  // epoch_conflict, stale_epoch, reclaims

 private:
  struct EpochState {
    std::uint32_t epoch = 0, last = 0;
    std::optional<std::uint32_t> cand;
    int chain = 0;
  };
  SeqVerdict check_(std::uint32_t epoch, std::uint32_t seq, std::optional<double> now);
  SeqVerdict in_epoch_(std::uint32_t seq);
  void anchor_(std::uint32_t seq);

  std::uint32_t max_jump_;
  int resync_after_;
  double takeover_s_;
  std::optional<std::uint32_t> epoch_;
  std::uint32_t last_ = 0;
  std::optional<std::uint32_t> cand_;
  int chain_ = 0;
  std::optional<double> live_at_;   // time of the current epoch's last accepted message
  std::uint64_t established_ = 0;   // messages accepted in the current epoch since it took over
  std::optional<EpochState> prev_;  // the epoch the last takeover replaced
};

}  // namespace mas::bus
