// Streaming extension of our firmware (protocol/serial.md 9), client side: the -'s' command,
// packets [0xA0|type][seq][len u16][payload][CRC-16/CCITT-FALSE u16], a receiver that finds
// packet boundaries again after corrupted or lost bytes, and the camera frame assembler.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "mas_protocol/serial.hpp"

namespace mas::serial::stream {

enum class Type : uint8_t { Sensors = 1, Image = 2, Info = 3, Reply = 4 };
const char* to_string(Type t);

// -'s' flags.
constexpr uint8_t kProx = 1, kSteps = 2, kCamera = 4;
constexpr uint8_t kPace = 8;  // -'s' flags bit 3: a byte budget follows (not a stream flag)
// Byte budget (100 B/s units): 0 the wire's 11520 B/s; the firmware clamps 1..9 to 10, above 115 to 0.
constexpr unsigned kBudgetMin = 10, kBudgetMax = 115;
constexpr double kBudgetUnit = 100.0;  // bytes per second
constexpr unsigned kRateMin = 20, kRateMax = 100;  // sensor packets per second
constexpr std::size_t kChunkMax = 1024;            // frame bytes per image packet
constexpr std::size_t kReplyMax = 141;             // reply bytes per reply packet

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor ("123456789" -> 0x29B1).
uint16_t crc16(const uint8_t* data, std::size_t n, uint16_t crc = 0xFFFF);

// -'s' rate flags 0x00: start streaming (rate clamped to 20..100 by the firmware) or stop (rate 0).
Bytes start_command(uint8_t rate, uint8_t flags);
// -'s' rate flags|8 budget 0x00: the same, paced at budget x 100 B/s (0: the wire); the info
// packets are version 2 and carry the budget in effect. A firmware without it sends version 1.
Bytes start_command(uint8_t rate, uint8_t flags, uint8_t budget);
inline Bytes stop_command() { return start_command(0, 0); }

struct Packet {
  Type type = Type::Sensors;
  uint8_t seq = 0;
  Bytes payload;
  bool operator==(const Packet& o) const { return type == o.type && seq == o.seq && payload == o.payload; }
};
Bytes encode(const Packet& p);
// Exactly one packet. Rejects bad_header (sync nibble, type), bad_size (length not allowed for
// the type, or bytes after the packet), truncated, bad_crc.
Result<Packet> decode_packet(const uint8_t* data, std::size_t n);

struct Sensors {
  std::optional<std::array<int16_t, kProxCount>> prox;  // calibrated, 0..4095
  std::optional<std::array<int16_t, 2>> steps;          // left, right, 16-bit wrapping
};
Sensors sensors(const Packet& p);  // p.type == Sensors (length checked by decode)
Packet encode_sensors(uint8_t seq, const Sensors& s);

struct Info {
  uint8_t version = 1;
  uint8_t rate = 0;          // sensor packets per second in effect; 0: the stream stopped
  uint8_t flags = 0;
  uint8_t mode = 1;          // camera window in effect: 0 grey, 1 RGB565
  uint16_t width = 0, height = 0;
  uint16_t frame_bytes = 0;  // bytes of one streamed frame (3 + pixels); 0: no camera
  uint8_t orientation = 0;   // camera mounting: 0 upright, 1 +90, 2 -90 degrees, 0xFF unknown
  // Version 2 (the stream was started with a budget): the budget in effect, 100 B/s units,
  // 0 the wire. Empty in version 1 packets (11 bytes).
  std::optional<uint8_t> budget;
};
Info info(const Packet& p);  // p.type == Info
Packet encode_info(uint8_t seq, const Info& i);

// Finds packets in the robot's byte stream. Bytes that cannot start a packet are skipped; a
// packet whose CRC fails costs one byte and the hunt goes on from the next, so a corrupted or
// lost byte loses only the packets it touched. A false header can delay the hunt by at most
// one maximal packet.
class Receiver {
 public:
  void feed(const uint8_t* data, std::size_t n);
  std::optional<Packet> next();
  uint64_t bad_crc() const { return bad_crc_; }
  uint64_t skipped() const { return skipped_; }
  uint64_t seq_gaps() const { return seq_gaps_; }  // packets lost between two good ones
  std::size_t buffered() const { return buf_.size() - head_; }
  void clear() { buf_.clear(); head_ = 0; last_seq_.reset(); }

 private:
  Bytes buf_;
  std::size_t head_ = 0;
  uint64_t bad_crc_ = 0, skipped_ = 0, seq_gaps_ = 0;
  std::optional<uint8_t> last_seq_;
};

// Reassembles camera frames from image packets (each frame is the -'I' reply bytes: header
// then pixels). A chunk that does not continue the frame (lost packet) drops the frame; the
// next chunk at offset 0 starts a new one.
class FrameAssembler {
 public:
  void set_frame_bytes(uint16_t n) { frame_bytes_ = n; have_ = 0; }
  // Returns a complete image when this chunk ends one.
  std::optional<Image> add(const Packet& chunk, bool after_gap);
  uint64_t dropped() const { return dropped_; }

 private:
  uint16_t frame_bytes_ = 0;
  std::size_t have_ = 0;
  Bytes frame_;
  uint64_t dropped_ = 0;
};

}  // namespace mas::serial::stream
