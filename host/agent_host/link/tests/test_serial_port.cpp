// SerialPort on a real pty: raw bytes both ways, deadlines, line reads, drains, hang-up detection,
// exclusive use, and clear errors for paths that are not serial devices.
#include <gtest/gtest.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "agent_host/link/serial_port.hpp"

using namespace agent::link;
using namespace std::chrono_literals;

namespace {

struct Pty {
  int master = -1;
  std::string path;
  Pty() {
    termios raw{};
    cfmakeraw(&raw);
    int slave = -1;
    char name[128];
    if (openpty(&master, &slave, name, &raw, nullptr) == 0) {
      path = name;
      ::close(slave);
    }
  }
  ~Pty() {
    if (master >= 0) ::close(master);
  }
  void send(const std::string& s) const { ASSERT_EQ(::write(master, s.data(), s.size()), (ssize_t)s.size()); }
};

}  // namespace

TEST(SerialPort, MovesRawBytesBothWays) {
  Pty pty;
  ASSERT_FALSE(pty.path.empty());
  SerialPort port;
  ASSERT_TRUE(port.open(pty.path)) << port.last_error();
  const std::vector<uint8_t> req{0xB2, 0x0D, 0x0A, 0x00, 0x11, 0x13};  // no CR/LF or XON/XOFF mangling
  ASSERT_EQ(port.write_all(req, Clock::now() + 100ms), Io::Ok);
  uint8_t got[6];
  ASSERT_EQ(::read(pty.master, got, sizeof got), 6);
  EXPECT_EQ(std::vector<uint8_t>(got, got + 6), req);
  pty.send(std::string("\x00\xff\r\n", 4));
  uint8_t back[4];
  ASSERT_EQ(port.read_exact(back, 4, Clock::now() + 200ms), Io::Ok);
  EXPECT_EQ(back[1], 0xff);
  EXPECT_EQ(back[2], '\r');
}

TEST(SerialPort, DeadlinesAndLines) {
  Pty pty;
  SerialPort port;
  ASSERT_TRUE(port.open(pty.path)) << port.last_error();
  uint8_t b[3];
  std::size_t got = 9;
  const auto t0 = Clock::now();
  EXPECT_EQ(port.read_exact(b, 3, t0 + 50ms, &got), Io::Timeout);
  EXPECT_EQ(got, 0u);
  EXPECT_GE(Clock::now() - t0, 50ms);
  EXPECT_LT(Clock::now() - t0, 500ms);
  pty.send("v,Version 1\r\nHW version: FFFF\r\nq,");
  std::string line;
  ASSERT_EQ(port.read_line(line, Clock::now() + 200ms), Io::Ok);
  EXPECT_EQ(line, "v,Version 1");
  ASSERT_EQ(port.read_line(line, Clock::now() + 200ms), Io::Ok);
  EXPECT_EQ(line, "HW version: FFFF");
  EXPECT_EQ(port.read_line(line, Clock::now() + 30ms), Io::Timeout);
  EXPECT_EQ(line, "q,");  // the partial line is handed back, not kept
  pty.send("1,2");
  EXPECT_EQ(port.drain(30ms, 1s), 3u);
  EXPECT_EQ(port.available(), 0u);
}

// A drain's wake callback runs before every wait, again by the time it asks for, while the
// drain still ends only when the line has been quiet for `quiet` (the client resends its stop
// there while proximity is stale).
TEST(SerialPort, DrainCallsItsWakeWhileItWaitsForQuiet) {
  Pty pty;
  SerialPort port;
  ASSERT_TRUE(port.open(pty.path)) << port.last_error();
  pty.send("noise");
  unsigned wakes = 0;
  const auto t0 = Clock::now();
  const std::size_t dropped = port.drain(80ms, 2s, [&] {
    ++wakes;
    return Clock::now() + 10ms;
  });
  const auto took = Clock::now() - t0;
  EXPECT_EQ(dropped, 5u);
  EXPECT_GE(took, 80ms);           // quiet for 80 ms, not the first 10 ms wake
  EXPECT_LT(took, 1500ms);         // and not the limit
  // (A machine that stalls this process past the quiet time may wake it only once.)
  if (took < 150ms) EXPECT_GE(wakes, 3u) << "the wake ran only " << wakes << " times in " << took.count() << " ns";
  EXPECT_GE(wakes, 1u);
  // A wake far off changes nothing: quiet ends the drain.
  pty.send("ab");
  EXPECT_EQ(port.drain(30ms, 1s, [] { return Clock::time_point::max(); }), 2u);
}

TEST(SerialPort, ReportsAHangUpWhenTheOtherEndCloses) {
  auto pty = std::make_unique<Pty>();
  SerialPort port;
  ASSERT_TRUE(port.open(pty->path)) << port.last_error();
  pty.reset();
  uint8_t b;
  EXPECT_EQ(port.read_exact(&b, 1, Clock::now() + 500ms), Io::HangUp);
}

TEST(SerialPort, RefusesASecondUserAndNonSerialPaths) {
  Pty pty;
  SerialPort a, b;
  ASSERT_TRUE(a.open(pty.path));
  EXPECT_FALSE(b.open(pty.path));
  EXPECT_NE(b.last_error().find("in use"), std::string::npos) << b.last_error();
  SerialPort c;
  EXPECT_FALSE(c.open("/nonexistent/rfcomm0"));
  EXPECT_NE(c.last_error().find("/nonexistent/rfcomm0"), std::string::npos);
  char tmpl[] = "/tmp/agent_link_notatty_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  ::close(fd);
  EXPECT_FALSE(c.open(tmpl));
  EXPECT_NE(c.last_error().find("not a serial device"), std::string::npos) << c.last_error();
  std::remove(tmpl);
}
