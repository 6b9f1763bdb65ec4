// The offset of the state server's mission clock from this host's (protocol/bus.md, "Clock
// offset"), estimated from NTP-style exchanges: the best of a window by round trip, unknown when
// no reply came for a while, drifting when it moves faster than any oscillator would. The same
// arithmetic as protocol/python/mas_protocol/clock_offset.py. Times are local mission s.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <deque>
#include <optional>

namespace agent_host::app {

struct OffsetSample {
  double offset = 0;  // remote minus local, s
  double delay = 0;   // network round trip, s (the offset's error is at most delay / 2)
  double at = 0;      // local mission time of the reply (t4)
};

inline OffsetSample offset_sample(double t1, double t2, double t3, double t4) {
  return {((t2 - t1) + (t3 - t4)) / 2.0, std::max(0.0, (t4 - t1) - (t3 - t2)), t4};
}

enum class OffsetStatus { Ok, Unknown, Drifting };

inline const char* to_string(OffsetStatus s) {
  return s == OffsetStatus::Ok ? "ok" : s == OffsetStatus::Unknown ? "unknown" : "drifting";
}

// Invariant: best() is the lowest-delay sample of the last `window` added.
class OffsetEstimator {
 public:
  struct Params {
    std::size_t window = 8;
    double max_age_s = 10.0;     // no reply for this long: unknown
    double max_drift = 1e-3;     // s/s
    double drift_span_s = 20.0;  // estimates this far apart measure drift
  };

  OffsetEstimator() : OffsetEstimator(Params{}) {}
  explicit OffsetEstimator(Params p) : p_(p) {}

  void add(const OffsetSample& s) {
    samples_.push_back(s);
    if (samples_.size() > p_.window) samples_.pop_front();
    const OffsetSample b = *best();
    history_.push_back({b.offset, b.delay, s.at});
    while (history_.size() > 2 && history_[1].at <= s.at - p_.drift_span_s) history_.pop_front();
  }

  std::optional<OffsetSample> best() const {
    if (samples_.empty()) return std::nullopt;
    return *std::min_element(samples_.begin(), samples_.end(),
                             [](const OffsetSample& a, const OffsetSample& b) { return a.delay < b.delay; });
  }

  // The estimate; nullopt when there is none or the newest reply is older than max_age_s.
  std::optional<OffsetSample> estimate(double now) const {
    if (samples_.empty() || now - samples_.back().at > p_.max_age_s) return std::nullopt;
    return best();
  }

  // s/s between the oldest kept estimate and the newest once a span apart; 0 while they agree
  // within their uncertainty (half their round trips + 5 ms).
  std::optional<double> drift() const {
    if (history_.size() < 2) return std::nullopt;
    const OffsetSample& a = history_.front();
    const OffsetSample& b = history_.back();
    if (b.at - a.at < p_.drift_span_s) return std::nullopt;
    if (std::abs(b.offset - a.offset) <= (a.delay + b.delay) / 2.0 + 0.005) return 0.0;
    return (b.offset - a.offset) / (b.at - a.at);
  }

  OffsetStatus status(double now) const {
    if (!estimate(now)) return OffsetStatus::Unknown;
    const auto d = drift();
    return d && std::abs(*d) > p_.max_drift ? OffsetStatus::Drifting : OffsetStatus::Ok;
  }

 private:
  Params p_;
  std::deque<OffsetSample> samples_;
  std::deque<OffsetSample> history_;
};

}  // namespace agent_host::app
