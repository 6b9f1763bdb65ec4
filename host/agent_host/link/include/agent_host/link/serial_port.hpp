// POSIX serial port opened raw at 115200 8N1 (an RFCOMM tty or a pty), with non-blocking reads
// and writes bounded by deadlines. No protocol knowledge here.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace agent::link {

using Clock = std::chrono::steady_clock;

enum class Io {
  Ok,       // all requested bytes moved
  Timeout,  // the deadline passed first
  HangUp,   // the other end went away (EIO / POLLHUP on a pty, RFCOMM disconnect)
  Error,    // any other OS error (see SerialPort::last_error)
};
const char* to_string(Io io);

class SerialPort {
 public:
  SerialPort() = default;
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  // Opens `path` raw (cfmakeraw, 8N1, CLOCAL, no flow control) at 115200 baud, non-blocking,
  // and takes an advisory exclusive lock so two hosts cannot share one robot. False on failure,
  // with the reason in last_error().
  bool open(const std::string& path);
  void close();
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  const std::string& last_error() const { return error_; }

  Io write_all(const uint8_t* data, std::size_t n, Clock::time_point deadline);
  Io write_all(const std::vector<uint8_t>& b, Clock::time_point deadline) {
    return write_all(b.data(), b.size(), deadline);
  }
  // Reads exactly n bytes (buffered bytes first); `got` reports how many arrived.
  Io read_exact(uint8_t* out, std::size_t n, Clock::time_point deadline, std::size_t* got = nullptr);
  // Reads what is there, waiting until `deadline` for at least one byte; `got` reports how
  // many (Ok when at least one arrived).
  Io read_some(uint8_t* out, std::size_t max, Clock::time_point deadline, std::size_t* got);
  // Reads one line ended by '\n' (a preceding '\r' is stripped) of at most `max` bytes. On a
  // timeout `line` holds the partial line, which is consumed.
  Io read_line(std::string& line, Clock::time_point deadline, std::size_t max = 256);
  // Bytes that are already waiting (buffered plus what the OS has), without blocking.
  std::size_t available();
  // Reads and discards until `quiet` passes with no byte or `limit` is reached; returns the
  // number of bytes discarded. `wake`, if set, is called before every wait and returns the
  // latest moment to call it again (it may write: the client resends its stop while it drains).
  std::size_t drain(Clock::duration quiet, Clock::duration limit,
                    const std::function<Clock::time_point()>& wake = nullptr);

 private:
  // Waits until readable or the deadline; fills buf_. Returns Ok when bytes were added.
  Io fill(Clock::time_point deadline);
  Io fail_from_errno(const char* what);

  int fd_ = -1;
  std::string path_;
  std::string error_;
  std::vector<uint8_t> buf_;  // bytes read from the OS but not yet consumed
  std::size_t head_ = 0;      // first unconsumed byte in buf_
};

}  // namespace agent::link
