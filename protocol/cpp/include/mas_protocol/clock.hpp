// C++ codec of the clock-offset payloads (protocol/bus.md, "Clock offset": kinds C and R, their
// own 4-byte header, layout version 1), mirroring protocol/python/mas_protocol/clock_offset.py.
// Decoders never throw and report a bus.md reason instead.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mas_protocol/bus.hpp"

namespace mas::clock {

constexpr std::uint8_t kVersion = 1;
constexpr std::size_t kRequestSize = 16, kReplySize = 32;

// Query payload on <p>/clock/<role>/<id>: t1 = the asker's mission clock when sent, s.
struct Request {
  static constexpr char kKind = 'C';
  std::uint16_t robot_id = bus::kNoRobot;
  std::uint32_t seq = 0;
  double t1 = 0;
};

// Reply: seq and t1 echoed; t2, t3 = the responder's mission clock at receipt and reply (t3 >= t2).
struct Reply {
  static constexpr char kKind = 'R';
  std::uint16_t robot_id = bus::kNoRobot;
  std::uint32_t seq = 0;
  double t1 = 0, t2 = 0, t3 = 0;
};

bus::Decoded<Request> decode_request(const std::uint8_t* data, std::size_t size);
bus::Decoded<Reply> decode_reply(const std::uint8_t* data, std::size_t size);

// Throw std::invalid_argument for what decoders would reject (a non-finite time, t3 < t2).
std::vector<std::uint8_t> encode(const Request& m);
std::vector<std::uint8_t> encode(const Reply& m);

// "<prefix>/clock/<role>/<id>"; the state server answers on role "server", id 0.
std::string key_clock(const std::string& prefix, const std::string& role = "server", int id = 0);

}  // namespace mas::clock
