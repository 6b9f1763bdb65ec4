// Receiver sequence state of one bus sender (see seq.hpp).
#include "mas_protocol/seq.hpp"

#include <stdexcept>

namespace mas::bus {

SeqTracker::SeqTracker(std::uint32_t max_jump, int resync_after, double takeover_s)
    : max_jump_(max_jump), resync_after_(resync_after), takeover_s_(takeover_s) {
  if (max_jump < 1 || max_jump >= 0x80000000u || resync_after < 1 || !(takeover_s >= 0.0))
    throw std::invalid_argument(
        "SeqTracker: 1 <= max_jump < 2^31, resync_after >= 1 and takeover_s >= 0");
}

SeqVerdict SeqTracker::check(std::uint32_t epoch, std::uint32_t seq) {
  return check_(epoch, seq, std::nullopt);
}

SeqVerdict SeqTracker::check(std::uint32_t epoch, std::uint32_t seq, double now_s) {
  return check_(epoch, seq, now_s);
}

void SeqTracker::anchor_(std::uint32_t seq) {
  last_ = seq;
  cand_.reset();
  chain_ = 0;
}

SeqVerdict SeqTracker::check_(std::uint32_t epoch, std::uint32_t seq, std::optional<double> now) {
  SeqVerdict v;
  if (!epoch_) {
    epoch_ = epoch;
    anchor_(seq);
  } else if (*epoch_ != epoch) {
    const bool back = prev_ && prev_->epoch == epoch;
    if (back && established_ < static_cast<std::uint64_t>(resync_after_)) {
      // The takeover was not confirmed by the new epoch: the old one resumes where it was.
      const EpochState cur{*epoch_, last_, cand_, chain_};
      epoch_ = prev_->epoch;
      last_ = prev_->last;
      cand_ = prev_->cand;
      chain_ = prev_->chain;
      prev_ = cur;
      ++reclaims;
      established_ = resync_after_;  // it was established before the takeover
      v = in_epoch_(seq);
      v.reclaim = true;
      if (v.accept && now) live_at_ = now;
      return v;
    }
    if (now && live_at_ && *now - *live_at_ < takeover_s_) {
      if (back) ++stale; else ++conflicts;
      v.reason = back ? "stale_epoch" : "epoch_conflict";
      return v;
    }
    prev_ = EpochState{*epoch_, last_, cand_, chain_};
    epoch_ = epoch;
    anchor_(seq);
    ++restarts;
    v.restart = true;
  } else {
    v = in_epoch_(seq);
    if (!v.accept) return v;
    if (now) live_at_ = now;
    ++established_;
    return v;
  }
  // the first message of an epoch
  ++accepted;
  established_ = 1;
  live_at_ = now;
  v.accept = true;
  return v;
}

SeqVerdict SeqTracker::in_epoch_(std::uint32_t seq) {
  SeqVerdict v;
  const std::uint32_t d = seq - last_;  // modulo 2^32
  if (d >= 1 && d <= max_jump_) {
    anchor_(seq);
    ++accepted;
    gaps += d - 1;
    v.accept = true;
    v.gap = d - 1;
    return v;
  }
  const bool duplicate = d == 0 || d > 0x80000000u;
  if (cand_ && seq - *cand_ >= 1 && seq - *cand_ <= max_jump_)
    ++chain_;
  else
    chain_ = 1;
  cand_ = seq;
  if (chain_ >= resync_after_) {
    anchor_(seq);
    ++accepted;
    ++resyncs;
    v.accept = true;
    v.resync = true;
    return v;
  }
  if (duplicate) ++duplicates; else ++jumps;
  v.reason = duplicate ? "duplicate" : "seq_jump";
  return v;
}

}  // namespace mas::bus
