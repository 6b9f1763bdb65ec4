// Line-oriented logging to stderr (one line per event, UTC time prefix, thread-safe) and the
// counted, rate-limited rejection of bad input that protocol/bus.md asks for.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

namespace agent_host::app {

enum class Level { Info, Warn, Error };
void log_line(Level level, const std::string& text);
inline void log_info(const std::string& t) { log_line(Level::Info, t); }
inline void log_warn(const std::string& t) { log_line(Level::Warn, t); }
inline void log_error(const std::string& t) { log_line(Level::Error, t); }

// Counts rejected inputs per reason; logs each reason at most once per `interval` (with the
// number suppressed since). Thread-safe: zenoh callbacks call it from their own threads.
class RejectCounter {
 public:
  explicit RejectCounter(std::chrono::seconds interval = std::chrono::seconds(10)) : interval_(interval) {}
  void reject(const std::string& reason, const std::string& detail);
  uint64_t total() const;
  std::map<std::string, uint64_t> snapshot() const;

 private:
  struct Entry {
    uint64_t count = 0, suppressed = 0;
    std::chrono::steady_clock::time_point last_log{};
    bool logged = false;
  };
  std::chrono::seconds interval_;
  mutable std::mutex mu_;
  std::map<std::string, Entry> by_reason_;
};

}  // namespace agent_host::app
