// The start-up IR calibration: a short ASCII session (N readings, K, N readings) on the robot's
// serial device before the control link takes it, and its JSON record for the run folder.
#include "ir_calibration.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include <unistd.h>

#include "agent_host/link/serial_port.hpp"
#include "log.hpp"

namespace agent_host::app {
namespace {

using agent::link::Io;
using agent::link::SerialPort;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

bool send(SerialPort& port, const std::string& text) {
  return port.write_all(reinterpret_cast<const uint8_t*>(text.data()), text.size(), Clock::now() + milliseconds(500)) == Io::Ok;
}

// Reads lines until one starts with `prefix` (banner text and noise before it are skipped).
bool expect_line(SerialPort& port, const std::string& prefix, Clock::time_point deadline, std::string& line) {
  while (Clock::now() < deadline) {
    if (port.read_line(line, deadline) != Io::Ok) return false;
    if (line.compare(0, prefix.size(), prefix) == 0) return true;
  }
  return false;
}

// One ASCII N: "n,v0,...,v7". False when no such reply came.
bool read_prox(SerialPort& port, Clock::duration wait, std::array<double, 8>& out) {
  std::string line;
  if (!send(port, "N\r") || !expect_line(port, "n,", Clock::now() + wait, line)) return false;
  std::array<int, 8> v{};
  if (std::sscanf(line.c_str(), "n,%d,%d,%d,%d,%d,%d,%d,%d", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6],
                  &v[7]) != 8)
    return false;
  for (std::size_t i = 0; i < 8; ++i) out[i] = v[i];
  return true;
}

bool mean_prox(SerialPort& port, int samples, Clock::duration wait, std::array<double, 8>& mean) {
  mean.fill(0);
  for (int n = 0; n < samples; ++n) {
    std::array<double, 8> one{};
    if (!read_prox(port, wait, one)) return false;
    for (std::size_t i = 0; i < 8; ++i) mean[i] += one[i] / samples;
  }
  return true;
}

std::string fixed(double v, int digits = 1) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

std::string quote(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    if (static_cast<unsigned char>(c) >= 0x20) q += c;
  }
  return q + "\"";
}

template <class A>
std::string list(const A& a, int digits) {
  std::string s = "[";
  for (std::size_t i = 0; i < a.size(); ++i) s += (i ? ", " : "") + fixed(static_cast<double>(a[i]), digits);
  return s + "]";
}

// One session on an open port; false when the robot did not answer the first N (not up yet).
bool session(SerialPort& port, const AgentConfig& cfg, IrCalibration& cal) {
  // Resynchronise as the link does (protocol/serial.md 7): end a binary batch or a partial
  // line, stop a stream a previous host left running, and drop what was pending.
  port.drain(milliseconds(20), milliseconds(300));
  static const uint8_t resync[] = {0, 0, 0, 0, 0, '\r', 0x8d, 0, 0, 0};
  port.write_all(resync, sizeof resync, Clock::now() + milliseconds(500));
  port.drain(milliseconds(60), milliseconds(2000));
  const auto wait = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(0.4 + 0.2 / cfg.time_scale));
  if (!mean_prox(port, cfg.ir_samples, wait, cal.before)) return false;
  cal.reached = true;
  std::string line;
  // K takes about a second of robot time; the first line comes at once, the second when done.
  const auto k_deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(3.0 + 1.5 / cfg.time_scale));
  if (!send(port, "K\r") || !expect_line(port, "k,", k_deadline, line)) {
    cal.error = "no reply to K (firmware without IR calibration?)";
    return true;
  }
  while (line.find("inish") == std::string::npos) {  // "k, Calibration finished"
    if (!expect_line(port, "k,", k_deadline, line)) {
      cal.error = "K started but did not say it finished";
      return true;
    }
  }
  if (!mean_prox(port, cfg.ir_samples, wait, cal.after)) {
    cal.error = "no proximity reading after K";
    return true;
  }
  cal.ran = true;
  return true;
}

}  // namespace

IrCalibration calibrate_ir(const AgentConfig& cfg, Clock::duration patience, const std::atomic<bool>& stop) {
  IrCalibration cal;
  cal.offsets = cfg.ir_offsets;
  if (!cfg.ir_calibrate) {
    cal.error = "off (ir.calibrate = false): ir.offsets as configured";
    return cal;
  }
  const auto t0 = Clock::now();
  const auto until = t0 + patience;
  auto backoff = milliseconds(250);
  for (;;) {
    SerialPort port;
    cal.error.clear();
    if (!port.open(cfg.device)) cal.error = port.last_error();
    else if (!session(port, cfg, cal)) cal.error = "no reply to N (is the robot on and running sercom?)";
    else break;
    // A path that does not exist will not appear by waiting (as the link decides).
    if (::access(cfg.device.c_str(), F_OK) != 0 || stop.load() || Clock::now() + backoff >= until) break;
    std::this_thread::sleep_for(backoff);
    backoff = std::min(backoff * 2, milliseconds(2000));
  }
  cal.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto& thr = cfg.controller.avoidance.thresholds;
  for (std::size_t i = 0; i < 8 && cal.reached; ++i) {
    if (cal.before[i] >= thr[i])
      cal.warnings.push_back("ps" + std::to_string(i) + " read " + fixed(cal.before[i], 0) +
                             " before K, at or above its threshold " + std::to_string(thr[i]) +
                             ": something is within a few cm of the robot, or the sensor's offset is large; K takes "
                             "it as the offset (start the robot in open space, or set ir.calibrate = false and "
                             "ir.offsets)");
    if (cal.ran && cal.after[i] >= thr[i] / 2.0)
      cal.warnings.push_back("ps" + std::to_string(i) + " still reads " + fixed(cal.after[i], 0) +
                             " after K: half its threshold is left");
  }
  if (cal.ran)
    for (std::size_t i = 0; i < 8; ++i) cal.offsets[i] = static_cast<int>(std::lround(std::max(0.0, cal.after[i])));
  return cal;
}

std::string calibration_json(const AgentConfig& cfg, const IrCalibration& cal) {
  std::ostringstream j;
  j << "{\n  \"robot_id\": " << cfg.robot_id << ",\n  \"device\": " << quote(cfg.device)
    << ",\n  \"calibrate\": " << (cfg.ir_calibrate ? "true" : "false") << ",\n  \"calibrated\": "
    << (cal.ran ? "true" : "false") << ",\n  \"error\": " << quote(cal.error) << ",\n  \"samples\": " << cfg.ir_samples;
  if (cal.reached) j << ",\n  \"before_k\": " << list(cal.before, 1) << ",\n  \"after_k\": " << list(cal.after, 1);
  j << ",\n  \"configured_offsets\": " << list(cfg.ir_offsets, 0) << ",\n  \"offsets\": " << list(cal.offsets, 0)
    << ",\n  \"thresholds\": " << list(cfg.controller.avoidance.thresholds, 0)
    << ",\n  \"wheel_factors\": " << list(cfg.wheel_factors, 4) << ",\n  \"camera_orientation\": "
    << cfg.camera_orientation << ",\n  \"wall_s\": " << fixed(cal.wall_s, 3) << ",\n  \"warnings\": [";
  for (std::size_t i = 0; i < cal.warnings.size(); ++i) j << (i ? ", " : "") << quote(cal.warnings[i]);
  j << "]\n}\n";
  return j.str();
}

}  // namespace agent_host::app
