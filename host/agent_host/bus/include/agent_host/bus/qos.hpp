// Quality of service of a publication, and the presets protocol/bus.md assigns to each key, so
// every C++ publisher of a key uses the contract's settings.
#pragma once

#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

enum class Reliability { Default = 0, Reliable = ZSHIM_RELIABLE, BestEffort = ZSHIM_BEST_EFFORT };
enum class Congestion { Default = 0, Drop = ZSHIM_CONGESTION_DROP, Block = ZSHIM_CONGESTION_BLOCK };
// Zenoh's priority levels, 1 (highest) .. 7; Default is Data.
enum class Priority {
  Default = 0,
  RealTime = ZSHIM_PRIORITY_REAL_TIME,
  InteractiveHigh = ZSHIM_PRIORITY_INTERACTIVE_HIGH,
  InteractiveLow = ZSHIM_PRIORITY_INTERACTIVE_LOW,
  DataHigh = ZSHIM_PRIORITY_DATA_HIGH,
  Data = ZSHIM_PRIORITY_DATA,
  DataLow = ZSHIM_PRIORITY_DATA_LOW,
  Background = ZSHIM_PRIORITY_BACKGROUND,
};

struct Qos {
  Reliability reliability = Reliability::Default;
  Congestion congestion = Congestion::Default;
  Priority priority = Priority::Default;
  bool express = false;  // send immediately instead of batching

  zshim_qos to_c() const noexcept {
    return zshim_qos{static_cast<int>(reliability), static_cast<int>(congestion),
                     static_cast<int>(priority), express ? 1 : 0};
  }
};

// Presets from the QoS table of protocol/bus.md.
namespace qos {
inline Qos pose() { return {Reliability::BestEffort, Congestion::Drop, Priority::RealTime, false}; }
inline Qos map() { return {Reliability::Reliable, Congestion::Drop, Priority::DataHigh, false}; }
inline Qos observation() { return {Reliability::Reliable, Congestion::Block, Priority::Data, false}; }
inline Qos telemetry() { return {Reliability::BestEffort, Congestion::Drop, Priority::Data, false}; }
inline Qos heartbeat() { return {Reliability::BestEffort, Congestion::Drop, Priority::Data, false}; }
inline Qos event() { return {Reliability::Reliable, Congestion::Block, Priority::InteractiveHigh, false}; }
inline Qos tracking() { return {Reliability::BestEffort, Congestion::Drop, Priority::Data, false}; }
}  // namespace qos

}  // namespace agent::bus
