// e-puck serial protocol, client side (protocol/serial.md): ASCII commands and replies, binary
// batches and their replies, camera images, firmware identification. Pure functions, no I/O.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace mas::serial {

using Bytes = std::vector<uint8_t>;

// Link facts: UART1 8N1 at 115200 baud, i.e. 10 bit times per byte.
constexpr unsigned kBaud = 115200;
constexpr double kSecondsPerByte = 10.0 / kBaud;
constexpr int kMaxSpeed = 1000;       // steps/s, the firmware clamps to +-1000
constexpr std::size_t kProxCount = 8;

// Why a byte sequence was rejected. `reason` is one short token (bad_size, bad_value,
// bad_command, bad_terminator, bad_header, no_terminator); `detail` is for the log.
struct Error {
  std::string reason;
  std::string detail;
};

// A value or the Error that prevented it. Small on purpose: C++17 has no std::expected.
template <class T>
class Result {
 public:
  Result(T v) : v_(std::move(v)) {}
  Result(Error e) : v_(std::move(e)) {}
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const T& value() const { return std::get<0>(v_); }
  T& value() { return std::get<0>(v_); }
  const T& operator*() const { return value(); }
  const T* operator->() const { return &value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

// ---------------------------------------------------------------------------------------------
// Binary mode. A request is a run of commands, each the byte -ASCII (two's complement) followed
// by its argument bytes, ended by 0x00. The replies of the "get" commands come back
// concatenated, in request order, after the terminator. All 16-bit values are little-endian.

// Binary command byte for an ASCII letter: -'N' = 0xB2.
constexpr uint8_t bin_code(char letter) { return static_cast<uint8_t>(256 - static_cast<uint8_t>(letter)); }
constexpr char bin_letter(uint8_t code) { return static_cast<char>(256 - code); }

// One binary command: its letter (case matters: 'a' raw acc, 'A' spheric acc) and argument bytes.
struct BinCommand {
  char letter = 0;
  Bytes args;
  bool operator==(const BinCommand& o) const { return letter == o.letter && args == o.args; }
};

// Argument bytes a binary command takes, or -1 when the letter is not a binary command the
// client knows (protocol/serial.md, binary table).
int bin_arg_count(char letter);

// Reply bytes of a "get" command. The image and floor sizes depend on the camera setting and
// the firmware, so they are passed in.
struct ReplyShape {
  std::size_t image_bytes = 3 + 40 * 40 * 2;  // 3 header bytes + pixels (default 40x40 RGB565)
  std::size_t floor_bytes = 6;                // 6 (BTcom/Webots/ours) or 10 (GCtronic cliff)
};
std::size_t bin_reply_bytes(char letter, const ReplyShape& shape);

struct BinRequest {
  std::vector<BinCommand> commands;
  bool operator==(const BinRequest& o) const { return commands == o.commands; }

  BinRequest& set_speeds(int16_t left, int16_t right);      // D: steps/s
  BinRequest& set_steps(int16_t left, int16_t right);       // P: overwrite the step counters
  BinRequest& set_led(uint8_t index, uint8_t state);        // L: 0..7 ring, 8 body, 9 front; 0/1/2
  BinRequest& set_watchdog(uint16_t timeout_ms);            // x (extension): 0 disables
  BinRequest& get(char letter);                              // N, Q, E, a, A, O, M, u, I, y
  bool has(char letter) const;
  std::size_t reply_bytes(const ReplyShape& shape) const;   // total over the get commands
};

Bytes encode(const BinRequest& req);  // commands then the 0x00 terminator
// Strict: known commands only, complete arguments, exactly one terminator at the very end.
Result<BinRequest> decode_bin_request(const uint8_t* data, std::size_t n);
inline Result<BinRequest> decode_bin_request(const Bytes& b) { return decode_bin_request(b.data(), b.size()); }

// Camera image as sent by -'I': [mode][width][height] then pixels, row-major, width per row.
// Grey: 1 byte per pixel. RGB565: 2 bytes per pixel, big-endian (RRRRRGGG GGGBBBBB).
struct Image {
  uint8_t mode = 1;    // 0 grey, 1 RGB565
  uint8_t width = 0;   // pixels
  uint8_t height = 0;  // pixels
  Bytes pixels;        // wire order, width*height*(mode==1 ? 2 : 1) bytes

  static std::size_t pixel_bytes(uint8_t mode, unsigned width, unsigned height);
  struct Rgb { uint8_t r, g, b; };
  Rgb rgb(unsigned x, unsigned y) const;    // 8-bit channels (RGB565 expanded by shifting)
  uint8_t grey(unsigned x, unsigned y) const;  // grey value, luma of RGB for colour images
  bool operator==(const Image& o) const {
    return mode == o.mode && width == o.width && height == o.height && pixels == o.pixels;
  }
};
Bytes encode(const Image& img);
Result<Image> decode_image(const uint8_t* data, std::size_t n);

// Decoded reply of a binary batch: the fields its get commands asked for.
struct BinReply {
  std::optional<std::array<int16_t, kProxCount>> prox;     // N: calibrated (ours/GCtronic >=0)
  std::optional<std::array<int16_t, kProxCount>> ambient;  // O
  std::optional<std::array<int16_t, 2>> steps;             // Q: left, right, 16-bit wrapping
  std::optional<std::array<int16_t, 2>> speeds;            // E: last commanded, steps/s
  std::optional<std::array<int16_t, 3>> acc;               // a: raw 12-bit, ~2048 at 0 g
  std::optional<std::array<float, 3>> acc_spheric;         // A: acceleration, orientation deg, inclination deg
  std::optional<std::array<int16_t, 3>> mic;               // u: amplitudes
  std::optional<std::vector<int16_t>> floor;               // M: 3 or 5 values
  std::optional<Image> image;                              // I
  struct Watchdog { uint16_t timeout_ms; uint32_t trips; };
  std::optional<Watchdog> watchdog;                        // y (extension)
};
// The reply must be exactly req.reply_bytes(shape) long (the caller reads that many bytes).
Result<BinReply> decode_bin_reply(const BinRequest& req, const uint8_t* data, std::size_t n,
                                  const ReplyShape& shape = {});
// Reply bytes for `req` from `rep` (fields the request asks for must be present).
Result<Bytes> encode_bin_reply(const BinRequest& req, const BinReply& rep);

// ---------------------------------------------------------------------------------------------
// ASCII mode: "X,arg,arg\r"; the reply is one line "x,v,v\r\n" (lower-case letter).

struct AsciiCommand {
  char letter = 0;            // upper-case command letter
  std::vector<int32_t> args;  // decimal integers
  bool extension = false;     // '#'-prefixed extension command (#W, #E)
  bool operator==(const AsciiCommand& o) const {
    return letter == o.letter && args == o.args && extension == o.extension;
  }
};
Bytes encode(const AsciiCommand& cmd);  // "X,a,b\r" or "#X,a\r"
// Accepts a trailing '\r', '\n' or "\r\n"; the letter is upper-cased as the firmware does.
Result<AsciiCommand> decode_ascii_request(std::string_view line);

// One reply line with its terminator stripped: the echo letter, then either integers or text.
struct AsciiReply {
  char letter = 0;              // lower-case echo letter
  bool extension = false;       // the reply started with '#' (#w, #e)
  std::vector<int32_t> values;  // comma-separated integers after the letter (if all numeric)
  std::string text;             // everything after "x," verbatim (for v, k, z)
};
// `line` without its "\r\n". Rejects non-printable bytes and a missing echo letter.
Result<AsciiReply> parse_ascii_reply(std::string_view line);
// A reply to `letter` with exactly `count` integers (e.g. 'n' with 8 values). `extension`
// expects the '#' prefix (#w).
Result<std::vector<int32_t>> parse_values(std::string_view line, char letter, std::size_t count,
                                          bool extension = false);

// Our firmware's command watchdog (protocol/serial.md 5.3): "#W,t" answered "#w,t,trips".
AsciiCommand watchdog_command(uint16_t timeout_ms);
// The prefix of a reply line that answers `cmd`: "v," ... "#w,"; "d" for a bare reply.
std::string reply_prefix(const AsciiCommand& cmd);

// Camera setting for J: mode 0 grey / 1 RGB565, width and height in pixels, zoom 1/2/4/8, window
// origin on the 640x480 sensor (-1 = centred).
struct CameraConfig {
  uint8_t mode = 1;
  uint16_t width = 40, height = 40, zoom = 8;
  int16_t x0 = -1, y0 = -1;
  std::size_t image_bytes() const { return 3 + Image::pixel_bytes(mode, width, height); }
  AsciiCommand command(bool with_origin) const;  // J,m,w,h,z[,x0,y0]
};

// ---------------------------------------------------------------------------------------------
// Firmware identification from the V reply (first line after "v,", plus the optional
// "HW version: %X" line).
enum class FirmwareKind { Unknown, Ours, GCtronic, Webots, BTcom };
struct FirmwareInfo {
  FirmwareKind kind = FirmwareKind::Unknown;
  std::string version;           // e.g. "Version 1.2.2 August 2008 GCtronic"
  std::optional<uint16_t> hw;    // HW version word, when reported
  // Capabilities derived from the kind (protocol/serial.md "Extensions").
  bool has_watchdog() const { return kind == FirmwareKind::Ours; }
  bool has_set_steps() const { return kind != FirmwareKind::BTcom; }
  // J,m,w,h,z,x1,y1: ours, GCtronic 1.2.2, Webots 1.5; BTcom and Webots 1.4 parse 4 values.
  bool j_takes_origin() const {
    return kind == FirmwareKind::Ours || kind == FirmwareKind::GCtronic ||
           (kind == FirmwareKind::Webots && version.rfind("Version 1.4", 0) != 0);
  }
  std::size_t floor_bytes() const { return kind == FirmwareKind::GCtronic ? 10 : 6; }
};
const char* to_string(FirmwareKind k);
// `v_line`: the line starting "v," (without terminator); `hw_line`: the next line if it is one.
Result<FirmwareInfo> identify(std::string_view v_line, std::string_view hw_line = {});

}  // namespace mas::serial
