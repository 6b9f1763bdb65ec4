// e-puck serial codec, client side, binary mode: batches, their replies (little-endian
// integers) and camera images (big-endian RGB565), as protocol/serial.md lays them out.
#include "mas_protocol/serial.hpp"

#include <cstring>

namespace mas::serial {
namespace {

Error err(const char* reason, std::string detail) { return Error{reason, std::move(detail)}; }

void put16(Bytes& out, int16_t v) {
  const auto u = static_cast<uint16_t>(v);
  out.push_back(static_cast<uint8_t>(u & 0xff));
  out.push_back(static_cast<uint8_t>(u >> 8));
}

int16_t get16(const uint8_t* p) {
  return static_cast<int16_t>(static_cast<uint16_t>(p[0] | (p[1] << 8)));
}

template <std::size_t N>
std::array<int16_t, N> get16s(const uint8_t* p) {
  std::array<int16_t, N> a{};
  for (std::size_t i = 0; i < N; ++i) a[i] = get16(p + 2 * i);
  return a;
}

template <std::size_t N>
void put16s(Bytes& out, const std::array<int16_t, N>& a) {
  for (auto v : a) put16(out, v);
}

std::string hex(uint8_t b) {
  static const char* d = "0123456789abcdef";
  return std::string("0x") + d[b >> 4] + d[b & 15];
}

// Strict decimal integer (optional leading '-'), whole string.

}  // namespace

// --- binary commands ---------------------------------------------------------------------------

int bin_arg_count(char letter) {
  switch (letter) {
    case 'D': case 'P': return 4;  // two int16
    case 'L': return 2;            // led index, state
    case 'W': return 3;            // I2C module, register, value (consumed, no effect on ours)
    case 'x': return 2;            // watchdog timeout, u16 ms (extension)
    case 's': return 2;            // streaming rate Hz, flags (extension, serial.md 9)
    case 'a': case 'A': case 'E': case 'M': case 'N': case 'O': case 'Q': case 'u': case 'I':
    case 'y':
      return 0;
    default: return -1;
  }
}

std::size_t bin_reply_bytes(char letter, const ReplyShape& shape) {
  switch (letter) {
    case 'a': return 6;
    case 'A': return 12;
    case 'E': return 4;
    case 'M': return shape.floor_bytes;
    case 'N': return 16;
    case 'O': return 16;
    case 'Q': return 4;
    case 'u': return 6;
    case 'I': return shape.image_bytes;
    case 'y': return 6;
    default: return 0;
  }
}

BinRequest& BinRequest::set_speeds(int16_t left, int16_t right) {
  BinCommand c{'D', {}};
  put16(c.args, left);
  put16(c.args, right);
  commands.push_back(std::move(c));
  return *this;
}

BinRequest& BinRequest::set_steps(int16_t left, int16_t right) {
  BinCommand c{'P', {}};
  put16(c.args, left);
  put16(c.args, right);
  commands.push_back(std::move(c));
  return *this;
}

BinRequest& BinRequest::set_led(uint8_t index, uint8_t state) {
  commands.push_back(BinCommand{'L', {index, state}});
  return *this;
}

BinRequest& BinRequest::set_watchdog(uint16_t timeout_ms) {
  commands.push_back(BinCommand{'x', {static_cast<uint8_t>(timeout_ms & 0xff), static_cast<uint8_t>(timeout_ms >> 8)}});
  return *this;
}

BinRequest& BinRequest::get(char letter) {
  commands.push_back(BinCommand{letter, {}});
  return *this;
}

bool BinRequest::has(char letter) const {
  for (const auto& c : commands)
    if (c.letter == letter) return true;
  return false;
}

std::size_t BinRequest::reply_bytes(const ReplyShape& shape) const {
  std::size_t n = 0;
  for (const auto& c : commands) n += bin_reply_bytes(c.letter, shape);
  return n;
}

Bytes encode(const BinRequest& req) {
  Bytes out;
  for (const auto& c : req.commands) {
    out.push_back(bin_code(c.letter));
    out.insert(out.end(), c.args.begin(), c.args.end());
  }
  if (req.terminated) out.push_back(0x00);
  return out;
}

Result<BinRequest> decode_bin_request(const uint8_t* data, std::size_t n) {
  BinRequest req;
  std::size_t i = 0;
  while (i < n) {
    const uint8_t code = data[i];
    if (code == 0x00) {
      if (i + 1 != n) return err("bad_format", "bytes after the 0x00 terminator at " + std::to_string(i));
      if (req.commands.empty()) return err("bad_size", "empty batch");
      return req;
    }
    if (code < 0x80) return err("bad_command", "positive byte " + hex(code) + " where a command was expected");
    const char letter = bin_letter(code);
    int nargs = bin_arg_count(letter);
    if (nargs < 0) return err("bad_command", "unknown binary command " + hex(code));
    if (letter == 's' && i + 2 < n && (data[i + 2] & 0x08)) nargs = 3;  // a byte budget follows (serial.md 9)
    if (i + 1 + static_cast<std::size_t>(nargs) > n)
      return err("truncated", std::string("bytes end inside the arguments of -'") + letter + "'");
    req.commands.push_back(BinCommand{letter, Bytes(data + i + 1, data + i + 1 + nargs)});
    i += 1 + static_cast<std::size_t>(nargs);
  }
  if (req.commands.empty()) return err("bad_size", "empty batch");
  req.terminated = false;
  return req;
}

// --- images ------------------------------------------------------------------------------------

std::size_t Image::pixel_bytes(uint8_t mode, unsigned width, unsigned height) {
  return static_cast<std::size_t>(width) * height * (mode == 1 ? 2 : 1);
}

Image::Rgb Image::rgb(unsigned x, unsigned y) const {
  const std::size_t i = static_cast<std::size_t>(y) * width + x;
  if (mode != 1) {
    const uint8_t v = pixels[i];
    return {v, v, v};
  }
  const uint8_t hi = pixels[2 * i], lo = pixels[2 * i + 1];
  return {static_cast<uint8_t>(hi & 0xF8),
          static_cast<uint8_t>(((hi & 0x07) << 5) | ((lo & 0xE0) >> 3)),
          static_cast<uint8_t>((lo & 0x1F) << 3)};
}

uint8_t Image::grey(unsigned x, unsigned y) const {
  if (mode != 1) return pixels[static_cast<std::size_t>(y) * width + x];
  const Rgb c = rgb(x, y);
  // ITU-R BT.601 luma, integer weights summing to 1024.
  return static_cast<uint8_t>((306 * c.r + 601 * c.g + 117 * c.b + 512) >> 10);
}

Bytes encode(const Image& img) {
  Bytes out;
  out.reserve(3 + img.pixels.size());
  out.push_back(img.mode);
  out.push_back(img.width);
  out.push_back(img.height);
  out.insert(out.end(), img.pixels.begin(), img.pixels.end());
  return out;
}

Result<Image> decode_image(const uint8_t* data, std::size_t n) {
  if (n < 3) return err("bad_size", "image shorter than its 3-byte header");
  Image img;
  img.mode = data[0];
  img.width = data[1];
  img.height = data[2];
  if (img.mode > 1) return err("bad_header", "image mode " + std::to_string(img.mode) + " (0 grey, 1 RGB565)");
  if (img.width == 0 || img.height == 0) return err("bad_header", "image of zero size");
  const std::size_t want = Image::pixel_bytes(img.mode, img.width, img.height);
  if (n - 3 != want)
    return err("bad_size", "image header says " + std::to_string(want) + " pixel bytes, got " +
                               std::to_string(n - 3));
  img.pixels.assign(data + 3, data + n);
  return img;
}

// --- binary replies ----------------------------------------------------------------------------

Result<BinReply> decode_bin_reply(const BinRequest& req, const uint8_t* data, std::size_t n,
                                  const ReplyShape& shape) {
  BinReply rep;
  std::size_t off = 0;
  for (const auto& c : req.commands) {
    std::size_t len = bin_reply_bytes(c.letter, shape);
    if (c.letter == 'I' && len == 0) {  // size from the header that precedes the pixels
      if (off + 3 > n) return err("bad_size", "reply ends inside the image header");
      len = 3 + Image::pixel_bytes(data[off], data[off + 1], data[off + 2]);
    }
    if (off + len > n)
      return err("bad_size", "reply of " + std::to_string(n) + " bytes ends inside the answer of -'" +
                                 std::string(1, c.letter) + "'");
    const uint8_t* p = data + off;
    switch (c.letter) {
      case 'N': rep.prox = get16s<8>(p); break;
      case 'O': rep.ambient = get16s<8>(p); break;
      case 'Q': rep.steps = get16s<2>(p); break;
      case 'E': rep.speeds = get16s<2>(p); break;
      case 'a': rep.acc = get16s<3>(p); break;
      case 'u': rep.mic = get16s<3>(p); break;
      case 'A': {
        std::array<float, 3> f{};
        std::memcpy(f.data(), p, 12);  // IEEE-754 little-endian, as on the dsPIC and on x86/ARM
        rep.acc_spheric = f;
        break;
      }
      case 'M': {
        std::vector<int16_t> v(len / 2);
        for (std::size_t k = 0; k < v.size(); ++k) v[k] = get16(p + 2 * k);
        rep.floor = std::move(v);
        break;
      }
      case 'y':
        rep.watchdog = BinReply::Watchdog{
            static_cast<uint16_t>(p[0] | (p[1] << 8)),
            static_cast<uint32_t>(p[2] | (p[3] << 8) | (p[4] << 16) | (static_cast<uint32_t>(p[5]) << 24))};
        break;
      case 'I': {
        auto img = decode_image(p, len);
        if (!img) return img.error();
        rep.image = std::move(img.value());
        break;
      }
      default: break;  // set commands have no reply bytes
    }
    off += len;
  }
  if (off != n)
    return err("bad_size", "reply of " + std::to_string(n) + " bytes, expected " + std::to_string(off));
  return rep;
}

Result<Bytes> encode_bin_reply(const BinRequest& req, const BinReply& rep) {
  Bytes out;
  auto missing = [](char l) { return err("bad_value", std::string("reply lacks the field of -'") + l + "'"); };
  for (const auto& c : req.commands) {
    switch (c.letter) {
      case 'N': if (!rep.prox) return missing('N'); put16s(out, *rep.prox); break;
      case 'O': if (!rep.ambient) return missing('O'); put16s(out, *rep.ambient); break;
      case 'Q': if (!rep.steps) return missing('Q'); put16s(out, *rep.steps); break;
      case 'E': if (!rep.speeds) return missing('E'); put16s(out, *rep.speeds); break;
      case 'a': if (!rep.acc) return missing('a'); put16s(out, *rep.acc); break;
      case 'u': if (!rep.mic) return missing('u'); put16s(out, *rep.mic); break;
      case 'A': {
        if (!rep.acc_spheric) return missing('A');
        const std::size_t at = out.size();
        out.resize(at + 12);
        std::memcpy(out.data() + at, rep.acc_spheric->data(), 12);
        break;
      }
      case 'M': if (!rep.floor) return missing('M'); for (auto v : *rep.floor) put16(out, v); break;
      case 'y': {
        if (!rep.watchdog) return missing('y');
        const uint16_t t = rep.watchdog->timeout_ms;
        const uint32_t k = rep.watchdog->trips;
        for (uint8_t b : {uint8_t(t), uint8_t(t >> 8), uint8_t(k), uint8_t(k >> 8), uint8_t(k >> 16), uint8_t(k >> 24)})
          out.push_back(b);
        break;
      }
      case 'I': {
        if (!rep.image) return missing('I');
        const Bytes b = encode(*rep.image);
        out.insert(out.end(), b.begin(), b.end());
        break;
      }
      default: break;
    }
  }
  return out;
}

}  // namespace mas::serial
