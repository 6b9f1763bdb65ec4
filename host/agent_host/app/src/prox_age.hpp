// Age of the proximity sample each control step uses (from its arrival on the host to the step,
// mission ms), as a histogram of 1 ms bins, for the status line's median and p99 (the link
// benchmark, tools/mas/bench/link_bench.py, reads them). The link's one-way transit comes on top.
#pragma once

#include <array>
#include <cstdint>

namespace agent_host::app {

class ProxAge {
 public:
  void add(double ms) {
    const double c = ms < 0 ? 0 : ms;
    ++bins_[c >= kBins - 1 ? kBins - 1 : static_cast<std::size_t>(c)];
    ++n_;
  }
  uint64_t count() const { return n_; }
  // Upper edge of the bin holding the q-quantile (ms); the last bin holds everything above it.
  unsigned quantile(double q) const {
    const auto want = static_cast<uint64_t>(q * static_cast<double>(n_) + 0.5);
    uint64_t seen = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      seen += bins_[i];
      if (seen >= want && seen > 0) return static_cast<unsigned>(i + 1);
    }
    return 0;
  }

 private:
  static constexpr std::size_t kBins = 2000;
  std::array<uint32_t, kBins> bins_{};
  uint64_t n_ = 0;
};

}  // namespace agent_host::app
