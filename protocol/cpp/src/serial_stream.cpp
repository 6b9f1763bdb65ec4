// Streaming packets of our firmware (protocol/serial.md 9): encode, strict decode, the
// resynchronising receiver and the frame assembler.
#include "mas_protocol/serial_stream.hpp"

#include <algorithm>

namespace mas::serial::stream {

namespace {

Error err(const char* reason, std::string detail) { return Error{reason, std::move(detail)}; }

bool known(uint8_t t) { return t >= 1 && t <= 4; }

bool length_ok(Type t, std::size_t n) {
  switch (t) {
    case Type::Sensors: return n == 0 || n == 4 || n == 12 || n == 16;
    case Type::Info: return n == 11 || n == 12;  // version 1, or 2 with the budget
    case Type::Image: return n > 2 && n <= 2 + kChunkMax;
    case Type::Reply: return n >= 1 && n <= kReplyMax;
  }
  return false;
}

// 0 when the 4 header bytes can start a packet (then *len is its payload length).
const char* header(const uint8_t* h, std::size_t* len) {
  if ((h[0] & 0xF0) != 0xA0 || !known(h[0] & 0x0F)) return "bad_header";
  *len = static_cast<std::size_t>(h[2] | (h[3] << 8));
  if (!length_ok(static_cast<Type>(h[0] & 0x0F), *len)) return "bad_size";
  return nullptr;
}

void put16(Bytes& b, uint16_t v) {
  b.push_back(static_cast<uint8_t>(v & 0xFF));
  b.push_back(static_cast<uint8_t>(v >> 8));
}

uint16_t get16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

}  // namespace

const char* to_string(Type t) {
  switch (t) {
    case Type::Sensors: return "sensors";
    case Type::Image: return "image";
    case Type::Info: return "info";
    case Type::Reply: return "reply";
  }
  return "?";
}

uint16_t crc16(const uint8_t* data, std::size_t n, uint16_t crc) {
  for (std::size_t i = 0; i < n; ++i) {
    crc = static_cast<uint16_t>(crc ^ (data[i] << 8));
    for (int k = 0; k < 8; ++k) crc = static_cast<uint16_t>(crc & 0x8000 ? (crc << 1) ^ 0x1021 : crc << 1);
  }
  return crc;
}

Bytes start_command(uint8_t rate, uint8_t flags) { return Bytes{bin_code('s'), rate, flags, 0x00}; }

Bytes start_command(uint8_t rate, uint8_t flags, uint8_t budget) {
  return Bytes{bin_code('s'), rate, static_cast<uint8_t>(flags | kPace), budget, 0x00};
}

Bytes encode(const Packet& p) {
  Bytes b{static_cast<uint8_t>(0xA0 | static_cast<uint8_t>(p.type)), p.seq};
  put16(b, static_cast<uint16_t>(p.payload.size()));
  b.insert(b.end(), p.payload.begin(), p.payload.end());
  put16(b, crc16(b.data(), b.size()));
  return b;
}

Result<Packet> decode_packet(const uint8_t* data, std::size_t n) {
  if (n < 4) return err("truncated", "a packet header is 4 bytes");
  std::size_t len = 0;
  if (const char* why = header(data, &len)) return err(why, "not a packet header");
  if (n < len + 6) return err("truncated", "packet of " + std::to_string(len + 6) + " bytes cut at " + std::to_string(n));
  if (n > len + 6) return err("bad_size", std::to_string(n - len - 6) + " bytes after the packet");
  if (crc16(data, len + 4) != get16(data + len + 4)) return err("bad_crc", "checksum mismatch");
  return Packet{static_cast<Type>(data[0] & 0x0F), data[1], Bytes(data + 4, data + 4 + len)};
}

Sensors sensors(const Packet& p) {
  Sensors s;
  const auto& b = p.payload;
  if (b.size() >= 12) {
    std::array<int16_t, kProxCount> v{};
    for (std::size_t k = 0; k < 4; ++k) {
      const uint8_t* q = b.data() + 3 * k;
      v[2 * k] = static_cast<int16_t>(q[0] | ((q[1] & 0x0F) << 8));
      v[2 * k + 1] = static_cast<int16_t>((q[1] >> 4) | (q[2] << 4));
    }
    s.prox = v;
  }
  if (b.size() == 4 || b.size() == 16)
    s.steps = std::array<int16_t, 2>{static_cast<int16_t>(get16(b.data() + b.size() - 4)),
                                     static_cast<int16_t>(get16(b.data() + b.size() - 2))};
  return s;
}

Packet encode_sensors(uint8_t seq, const Sensors& s) {
  Packet p{Type::Sensors, seq, {}};
  if (s.prox)
    for (std::size_t k = 0; k < 8; k += 2) {
      const auto a = static_cast<uint16_t>(std::clamp<int>((*s.prox)[k], 0, 4095));
      const auto c = static_cast<uint16_t>(std::clamp<int>((*s.prox)[k + 1], 0, 4095));
      p.payload.push_back(static_cast<uint8_t>(a & 0xFF));
      p.payload.push_back(static_cast<uint8_t>((a >> 8) | ((c & 0x0F) << 4)));
      p.payload.push_back(static_cast<uint8_t>(c >> 4));
    }
  if (s.steps) {
    put16(p.payload, static_cast<uint16_t>((*s.steps)[0]));
    put16(p.payload, static_cast<uint16_t>((*s.steps)[1]));
  }
  return p;
}

Info info(const Packet& p) {
  const uint8_t* b = p.payload.data();
  Info i;
  i.version = b[0];
  i.rate = b[1];
  i.flags = b[2];
  i.mode = b[3];
  i.width = get16(b + 4);
  i.height = get16(b + 6);
  i.frame_bytes = get16(b + 8);
  i.orientation = b[10];
  if (p.payload.size() >= 12) i.budget = b[11];
  return i;
}

Packet encode_info(uint8_t seq, const Info& i) {
  Packet p{Type::Info, seq, {i.version, i.rate, i.flags, i.mode}};
  put16(p.payload, i.width);
  put16(p.payload, i.height);
  put16(p.payload, i.frame_bytes);
  p.payload.push_back(i.orientation);
  if (i.budget) p.payload.push_back(*i.budget);
  return p;
}

void Receiver::feed(const uint8_t* data, std::size_t n) {
  if (head_ > 4096) {  // keep the buffer small: drop what was consumed
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(head_));
    head_ = 0;
  }
  buf_.insert(buf_.end(), data, data + n);
}

std::optional<Packet> Receiver::next() {
  while (buf_.size() - head_ >= 4) {
    const uint8_t* h = buf_.data() + head_;
    std::size_t len = 0;
    if (header(h, &len)) {
      ++head_;
      ++skipped_;
      continue;
    }
    if (buf_.size() - head_ < len + 6) return std::nullopt;
    auto p = decode_packet(h, len + 6);
    if (!p) {
      ++bad_crc_;
      ++head_;
      ++skipped_;
      continue;
    }
    head_ += len + 6;
    if (last_seq_ && p->seq != static_cast<uint8_t>(*last_seq_ + 1)) ++seq_gaps_;
    last_seq_ = p->seq;
    return std::move(p.value());
  }
  return std::nullopt;
}

std::optional<Image> FrameAssembler::add(const Packet& chunk, bool after_gap) {
  if (chunk.payload.size() < 3 || frame_bytes_ < 3) return std::nullopt;
  const uint16_t off = get16(chunk.payload.data());
  const std::size_t n = chunk.payload.size() - 2;
  if (off == 0) {
    if (have_ > 0) ++dropped_;  // the previous frame never completed
    frame_.assign(frame_bytes_, 0);
    have_ = 0;
  } else if (after_gap || off != have_ || have_ == 0) {
    if (have_ > 0) ++dropped_;
    have_ = 0;
    return std::nullopt;
  }
  if (off + n > frame_bytes_) {
    ++dropped_;
    have_ = 0;
    return std::nullopt;
  }
  std::copy(chunk.payload.begin() + 2, chunk.payload.end(), frame_.begin() + off);
  have_ = off + n;
  if (have_ < frame_bytes_) return std::nullopt;
  have_ = 0;
  auto img = decode_image(frame_.data(), frame_.size());
  if (!img) {
    ++dropped_;
    return std::nullopt;
  }
  return std::move(img.value());
}

}  // namespace mas::serial::stream
