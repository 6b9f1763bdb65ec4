// Raw serial port over termios and poll(2): deadlines instead of blocking calls, hang-ups
// reported as such so the link can reconnect.
#include "agent_host/link/serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>

namespace agent::link {
namespace {

int ms_until(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  if (left <= 0) return 0;
  return left > 60000 ? 60000 : static_cast<int>(left) + 1;  // round up: never spin at 0 ms
}

}  // namespace

const char* to_string(Io io) {
  switch (io) {
    case Io::Ok: return "ok";
    case Io::Timeout: return "timeout";
    case Io::HangUp: return "hang-up";
    default: return "error";
  }
}

SerialPort::~SerialPort() { close(); }

bool SerialPort::open(const std::string& path) {
  close();
  path_ = path;
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    error_ = "cannot open " + path + ": " + std::strerror(errno);
    return false;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    error_ = path + " is in use by another process (" + std::strerror(errno) + ")";
    ::close(fd);
    return false;
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    error_ = path + " is not a serial device: " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS);
  tio.c_iflag &= ~(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, B115200);
  ::cfsetospeed(&tio, B115200);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    error_ = "cannot configure " + path + ": " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  ::tcflush(fd, TCIOFLUSH);
  fd_ = fd;
  buf_.clear();
  head_ = 0;
  error_.clear();
  return true;
}

void SerialPort::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  buf_.clear();
  head_ = 0;
}

Io SerialPort::fail_from_errno(const char* what) {
  const int e = errno;
  error_ = std::string(what) + " " + path_ + ": " + std::strerror(e);
  // A pty whose master closed gives EIO; a dropped RFCOMM link gives EIO or ENODEV/ENXIO.
  return (e == EIO || e == ENODEV || e == ENXIO || e == EPIPE) ? Io::HangUp : Io::Error;
}

Io SerialPort::write_all(const uint8_t* data, std::size_t n, Clock::time_point deadline) {
  if (fd_ < 0) return Io::HangUp;
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd_, data + done, n - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
      continue;
    }
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return fail_from_errno("write to");
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, ms_until(deadline));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return fail_from_errno("poll");
    if (r == 0) return Io::Timeout;
    if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) {
      error_ = path_ + " hung up";
      return Io::HangUp;
    }
  }
  return Io::Ok;
}

Io SerialPort::fill(Clock::time_point deadline) {
  if (fd_ < 0) return Io::HangUp;
  if (head_ > 0 && head_ == buf_.size()) {
    buf_.clear();
    head_ = 0;
  }
  uint8_t tmp[4096];
  bool hup = false;
  for (;;) {
    const ssize_t r = ::read(fd_, tmp, sizeof tmp);
    if (r > 0) {
      buf_.insert(buf_.end(), tmp, tmp + r);
      return Io::Ok;
    }
    // A raw tty with VMIN = VTIME = 0 returns 0 when no byte is waiting, so 0 alone is not end
    // of file; a hang-up shows as EIO, or as POLLHUP followed by a read with no data.
    if (r < 0 && errno == EINTR) continue;
    if (r < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return fail_from_errno("read from");
    if (hup) {
      error_ = path_ + " hung up";
      return Io::HangUp;
    }
    const int wait = ms_until(deadline);
    if (wait == 0) return Io::Timeout;
    pollfd p{fd_, POLLIN, 0};
    const int pr = ::poll(&p, 1, wait);
    if (pr < 0 && errno == EINTR) continue;
    if (pr < 0) return fail_from_errno("poll");
    if (pr == 0) return Io::Timeout;
    hup = (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0;
  }
}

Io SerialPort::read_exact(uint8_t* out, std::size_t n, Clock::time_point deadline, std::size_t* got) {
  std::size_t done = 0;
  Io st = Io::Ok;
  while (done < n) {
    const std::size_t have = buf_.size() - head_;
    if (have > 0) {
      const std::size_t take = have < n - done ? have : n - done;
      std::memcpy(out + done, buf_.data() + head_, take);
      head_ += take;
      done += take;
      continue;
    }
    st = fill(deadline);
    if (st != Io::Ok) break;
  }
  if (got) *got = done;
  return done == n ? Io::Ok : st;
}

Io SerialPort::read_some(uint8_t* out, std::size_t max, Clock::time_point deadline, std::size_t* got) {
  *got = 0;
  if (buf_.size() == head_) {
    const Io st = fill(deadline);
    if (st != Io::Ok) return st;
  }
  const std::size_t take = std::min(max, buf_.size() - head_);
  std::memcpy(out, buf_.data() + head_, take);
  head_ += take;
  *got = take;
  return Io::Ok;
}

Io SerialPort::read_line(std::string& line, Clock::time_point deadline, std::size_t max) {
  line.clear();
  for (;;) {
    while (head_ < buf_.size()) {
      const char c = static_cast<char>(buf_[head_++]);
      if (c == '\n') {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        return Io::Ok;
      }
      line.push_back(c);
      if (line.size() > max) {
        error_ = "line longer than " + std::to_string(max) + " bytes";
        return Io::Error;
      }
    }
    const Io st = fill(deadline);
    if (st != Io::Ok) return st;
  }
}

std::size_t SerialPort::available() {
  if (fd_ >= 0) {
    const Io st = fill(Clock::now());
    (void)st;  // a timeout here only means nothing new arrived
  }
  return buf_.size() - head_;
}

std::size_t SerialPort::drain(Clock::duration quiet, Clock::duration limit,
                              const std::function<Clock::time_point()>& wake) {
  std::size_t dropped = buf_.size() - head_;
  buf_.clear();
  head_ = 0;
  const auto end = Clock::now() + limit;
  auto quiet_end = Clock::now() + quiet;
  while (fd_ >= 0) {
    const auto now = Clock::now();
    const auto stop = quiet_end < end ? quiet_end : end;
    if (now >= stop) break;
    auto until = stop;
    if (wake) {
      const auto w = wake();
      if (fd_ < 0) break;
      if (w < until) until = w > now ? w : now + std::chrono::milliseconds(1);
    }
    const Io st = fill(until);
    if (st == Io::Ok) {
      dropped += buf_.size();
      buf_.clear();
      head_ = 0;
      quiet_end = Clock::now() + quiet;
      continue;
    }
    if (st != Io::Timeout) break;
  }
  return dropped;
}

}  // namespace agent::link
