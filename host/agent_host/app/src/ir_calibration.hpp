// ir_calibration.hpp: the agent host's start-up IR calibration. With the robot in open space it
// reads the proximity sensors, sends the stock `K` (the firmware averages about a second of
// readings as its offsets, protocol/serial.md 5.1), and reads them back: the means after K are
// the offsets the host subtracts from then on. Runs on its own short serial session before the
// control link opens, so it works the same with stock firmware and ours.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <string>
#include <vector>

#include "config.hpp"

namespace agent_host::app {

struct IrCalibration {
  bool ran = false;                    // K was sent and the firmware said it finished
  bool reached = false;                // the robot answered on the serial link at all
  std::string error;                   // why the calibration did not run or finish; "" when it did
  std::array<double, 8> before{};      // mean reading in open space before K
  std::array<double, 8> after{};       // mean reading after K (what K left over)
  std::array<int, 8> offsets{};        // subtracted from each reading from now on
  std::vector<std::string> warnings;   // sensors that do not look like open space
  double wall_s = 0;                   // how long it took
};

// Runs the calibration on cfg.device (retrying the open and the first reply for up to
// `patience`, as the link does for a robot that is still booting) unless `stop` turns true.
// With cfg.ir_calibrate false it only returns cfg.ir_offsets.
IrCalibration calibrate_ir(const AgentConfig& cfg, std::chrono::steady_clock::duration patience,
                           const std::atomic<bool>& stop);

// The record written to cfg.ir_calibration_file (JSON): what was measured and what is used.
std::string calibration_json(const AgentConfig& cfg, const IrCalibration& cal);

}  // namespace agent_host::app
