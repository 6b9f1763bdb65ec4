// Receiver sequence state of one bus sender (see seq.hpp).
#include "mas_protocol/seq.hpp"

#include <stdexcept>

namespace mas::bus {

SeqTracker::SeqTracker(std::uint32_t max_jump, int resync_after)
    : max_jump_(max_jump), resync_after_(resync_after) {
  if (max_jump < 1 || max_jump >= 0x80000000u || resync_after < 1)
    throw std::invalid_argument("SeqTracker: 1 <= max_jump < 2^31 and resync_after >= 1");
}

SeqVerdict SeqTracker::check(std::uint32_t epoch, std::uint32_t seq) {
  SeqVerdict v;
  if (!epoch_ || *epoch_ != epoch) {
    v.restart = epoch_.has_value();
    epoch_ = epoch;
    last_ = seq;
    cand_.reset();
    chain_ = 0;
    ++accepted;
    restarts += v.restart;
    v.accept = true;
    return v;
  }
  const std::uint32_t d = seq - last_;  // modulo 2^32
  if (d >= 1 && d <= max_jump_) {
    last_ = seq;
    cand_.reset();
    chain_ = 0;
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
    last_ = seq;
    cand_.reset();
    chain_ = 0;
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
