// stderr log lines and the reject counter.
#include "log.hpp"

#include <cstdio>
#include <ctime>

namespace agent_host::app {

void log_line(Level level, const std::string& text) {
  static std::mutex mu;
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%H:%M:%S", &tm);
  const char* tag = level == Level::Info ? "" : level == Level::Warn ? "warning: " : "error: ";
  std::lock_guard<std::mutex> lock(mu);
  std::fprintf(stderr, "%s.%03dZ %s%s\n", stamp, static_cast<int>(ms), tag, text.c_str());
  std::fflush(stderr);
}

void RejectCounter::reject(const std::string& reason, const std::string& detail) {
  const auto now = std::chrono::steady_clock::now();
  uint64_t suppressed = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    Entry& e = by_reason_[reason];
    ++e.count;
    if (e.logged && now - e.last_log < interval_) {
      ++e.suppressed;
      return;
    }
    e.logged = true;
    e.last_log = now;
    suppressed = e.suppressed;
    e.suppressed = 0;
  }
  std::string line = "rejected input: " + reason + (detail.empty() ? "" : ": " + detail);
  if (suppressed) line += " (" + std::to_string(suppressed) + " more since the last report)";
  log_warn(line);
}

uint64_t RejectCounter::total() const {
  std::lock_guard<std::mutex> lock(mu_);
  uint64_t n = 0;
  for (const auto& [r, e] : by_reason_) n += e.count;
  return n;
}

std::map<std::string, uint64_t> RejectCounter::snapshot() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::map<std::string, uint64_t> out;
  for (const auto& [r, e] : by_reason_) out[r] = e.count;
  return out;
}

}  // namespace agent_host::app
