// The client against stock firmware, emulated on the wire (GCtronic 1.2.2 asercom and BTcom
// 2.0 replies, as in the reference): identification, no watchdog extension sent, J with or
// without a window origin, and the poll batch.
#include <gtest/gtest.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <string>
#include <thread>

#include "agent_host/link/epuck_client.hpp"

using namespace agent::link;
namespace ser = mas::serial;

namespace {

// Answers like stock sercom: ASCII lines and binary batches ended by 0x00; records the traffic.
class StockRobot {
 public:
  explicit StockRobot(std::string version, bool two_line_v) : version_(std::move(version)), two_(two_line_v) {
    termios raw{};
    cfmakeraw(&raw);
    int s = -1;
    char name[128];
    openpty(&m_, &s, name, &raw, nullptr);
    ::close(s);
    path_ = name;
    const std::string banner = "Selector pos 3\r\n\f\aWELCOME to the SerCom protocol on e-Puck\r\n";
    ::write(m_, banner.data(), banner.size());
    t_ = std::thread([this] { run(); });
  }
  ~StockRobot() {
    stop_ = true;
    t_.join();
    ::close(m_);
  }
  const std::string& path() const { return path_; }
  std::string seen;  // every byte received (read only after the client closed)
  std::atomic<int16_t> left{0}, right{0};

 private:
  void reply(const std::string& s) { ::write(m_, s.data(), s.size()); }
  void ascii(const std::string& line) {
    const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(line[0])));
    if (c == 'V') reply("v," + version_ + "\r\n" + (two_ ? "HW version: FFFF\r\n" : ""));
    else if (c == 'J') reply("j\r\n");
    else if (c == 'I') reply("i,1,40,40,8,3200\r\n");
    else if (c == 'S') { left = right = 0; reply("s\r\n"); }
    else reply("z,Command not found\r\n");
  }
  void run() {
    std::string buf;
    uint8_t b[256];
    while (!stop_) {
      const ssize_t n = ::read(m_, b, sizeof b);
      if (n > 0) { buf.append(reinterpret_cast<char*>(b), static_cast<size_t>(n)); seen.append(reinterpret_cast<char*>(b), static_cast<size_t>(n)); }
      else std::this_thread::sleep_for(std::chrono::milliseconds(1));
      for (bool progress = true; progress && !buf.empty();) {
        progress = false;
        const auto c0 = static_cast<uint8_t>(buf[0]);
        if (c0 == 0 || c0 == '\r' || c0 == '\n') { buf.erase(0, 1); progress = true; continue; }
        if (c0 < 0x80) {
          const auto end = buf.find_first_of("\r\n");
          if (end == std::string::npos) break;
          ascii(buf.substr(0, end));
          buf.erase(0, end + 1);
          progress = true;
          continue;
        }
        std::size_t end = 0;  // walk the commands: argument bytes may be 0x00
        while (end < buf.size() && buf[end] != '\0') {
          const auto code = static_cast<uint8_t>(buf[end]);
          const int args = code >= 0x80 ? ser::bin_arg_count(ser::bin_letter(code)) : 0;
          end += 1 + static_cast<std::size_t>(args < 0 ? 0 : args);
        }
        if (end >= buf.size()) break;  // the batch is not complete yet
        auto req = ser::decode_bin_request(reinterpret_cast<const uint8_t*>(buf.data()), end + 1);
        buf.erase(0, end + 1);
        progress = true;
        if (!req) continue;
        std::string out;
        for (const auto& cmd : req->commands) {
          if (cmd.letter == 'D') { left = static_cast<int16_t>(cmd.args[0] | cmd.args[1] << 8); right = static_cast<int16_t>(cmd.args[2] | cmd.args[3] << 8); }
          if (cmd.letter == 'N') for (int i = 0; i < 8; ++i) out += std::string{static_cast<char>(10 * i), 0};
          if (cmd.letter == 'Q') out += std::string("\x10\x00\x20\x00", 4);
        }
        reply(out);
      }
    }
  }
  std::string version_;
  bool two_;
  int m_ = -1;
  std::string path_;
  std::atomic<bool> stop_{false};
  std::thread t_;
};

}  // namespace

TEST(StockFirmware, GCtronicAsercomWorksWithoutTheWatchdogExtension) {
  StockRobot robot("Version 1.2.2 August 2008 GCtronic", true);
  ClientOptions o;
  o.device = robot.path();
  o.strip_rows = 5;
  EpuckClient c(o);
  ASSERT_TRUE(c.connect()) << c.last_error();
  EXPECT_EQ(c.firmware().kind, ser::FirmwareKind::GCtronic);
  auto s = c.poll({150, 120});
  ASSERT_TRUE(s) << c.last_error();
  EXPECT_EQ(s->prox[3], 30);
  EXPECT_EQ(robot.left, 150);
  EXPECT_EQ(robot.right, 120);
  EXPECT_TRUE(c.stop());
  EXPECT_EQ(robot.left, 0);
  c.close();
  EXPECT_EQ(robot.seen.find('#'), std::string::npos) << "sent an extension to stock firmware";
  EXPECT_NE(robot.seen.find("J,1,40,40,8,-1,-1\r"), std::string::npos);
  EXPECT_EQ(c.strips_per_image(), 8u);
}

TEST(StockFirmware, BTcomGetsTheFourValueJAndWholeImages) {
  StockRobot robot("Version 2.0.0 January 2008", false);
  ClientOptions o;
  o.device = robot.path();
  o.strip_rows = 5;
  EpuckClient c(o);
  ASSERT_TRUE(c.connect()) << c.last_error();
  EXPECT_EQ(c.firmware().kind, ser::FirmwareKind::BTcom);
  EXPECT_FALSE(c.firmware().hw);
  c.close();
  EXPECT_NE(robot.seen.find("J,1,40,40,8\r"), std::string::npos);
  EXPECT_EQ(c.strips_per_image(), 1u);
  EXPECT_EQ(robot.seen.find('#'), std::string::npos);
}
