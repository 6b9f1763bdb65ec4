// Helpers of the bus tests: a free loopback TCP port per test (never the fixed 7447, teammates
// run tests at the same time), waiting with a deadline, a sample inbox and test payloads.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "agent_host/bus/subscriber.hpp"

namespace bus_test {

inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("socket() failed");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(fd);
    throw std::runtime_error("bind/getsockname failed");
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

inline std::string loopback_endpoint() { return "tcp/127.0.0.1:" + std::to_string(free_port()); }

// Polls cond every 5 ms until it holds or timeout passes; returns its last value.
inline bool wait_until(const std::function<bool()>& cond,
                       std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!cond()) {
    if (std::chrono::steady_clock::now() > deadline) return cond();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// Collects (key, payload) of every sample; handler() is thread-safe.
struct Inbox {
  std::mutex m;
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> got;
  agent::bus::SampleHandler handler() {
    return [this](const agent::bus::Sample& s) {
      std::lock_guard<std::mutex> lock(m);
      got.emplace_back(std::string(s.key), s.payload.to_vector());
    };
  }
  size_t size() {
    std::lock_guard<std::mutex> lock(m);
    return got.size();
  }
};

inline std::vector<std::uint8_t> pattern(int i) {
  std::vector<std::uint8_t> v(static_cast<size_t>(1 + (i * 37) % 900));
  for (size_t k = 0; k < v.size(); ++k) v[k] = static_cast<std::uint8_t>(i * 31 + k * 7);
  return v;
}

}  // namespace bus_test
