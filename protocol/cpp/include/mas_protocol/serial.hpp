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
  // 3 header bytes + pixels (default 40x40 RGB565); 0: take the size from the image header.
  std::size_t image_bytes = 3 + 40 * 40 * 2;
  std::size_t floor_bytes = 6;                // 6 (BTcom/Webots/ours) or 10 (GCtronic cliff)
};
std::size_t bin_reply_bytes(char letter, const ReplyShape& shape);

struct BinRequest {
  std::vector<BinCommand> commands;
  // False for a batch sent without its 0x00 (stock clients do this for setters): it acts, but
  // leaves the firmware in binary mode.
  bool terminated = true;
  bool operator==(const BinRequest& o) const { return commands == o.commands && terminated == o.terminated; }

  BinRequest& set_speeds(int16_t left, int16_t right);      // D: steps/s
  BinRequest& set_steps(int16_t left, int16_t right);       // P: overwrite the step counters
  BinRequest& set_led(uint8_t index, uint8_t state);        // L: 0..7 ring, 8 body, 9 front; 0/1/2
  BinRequest& set_watchdog(uint16_t timeout_ms);            // x (extension): 0 disables
  BinRequest& get(char letter);                              // N, Q, E, a, A, O, M, u, I, y
  bool has(char letter) const;
  std::size_t reply_bytes(const ReplyShape& shape) const;   // total over the get commands
};

Bytes encode(const BinRequest& req);  // commands then the 0x00 terminator (if terminated)
// Strict: known commands only (bad_command), complete arguments (truncated), nothing after the
// terminator (bad_format), at least one command (bad_size). No 0x00 at all: terminated = false.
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
// ASCII mode: "X,arg,arg\r"; replies are lines "x,v,v\r\n" starting with the lower-case letter.

constexpr std::size_t kMaxLine = 63;  // bytes of line content the firmware accepts

struct AsciiCommand {
  char letter = 0;            // upper-case command letter
  std::vector<int32_t> args;  // decimal integers (the firmware saturates them to int16)
  bool extension = false;     // '#'-prefixed extension command (#W, #E)
  bool operator==(const AsciiCommand& o) const {
    return letter == o.letter && args == o.args && extension == o.extension;
  }
  std::string name() const { return (extension ? "#" : "") + std::string(1, letter); }  // "D", "#W"
};
Bytes encode(const AsciiCommand& cmd);  // canonical form "X,a,b\r" or "#X,a\r"

// A whole ASCII request as it travels: bytes the idle parser ignores (CR, LF, NUL), the line
// content, and its terminator (CR or LF, then any CR/LF/NUL).
struct AsciiRequest {
  Bytes lead;
  std::string text;  // verbatim, e.g. "D, 50 , -50"
  Bytes term;
  AsciiCommand cmd;  // decoded as the firmware does (protocol/serial.md 3)
};
Bytes encode(const AsciiRequest& req);  // lead + text + term
// Rejects: no_terminator, too_long (content over kMaxLine), bad_command (not a command our
// firmware implements), bad_format (bytes after the terminator). Arguments follow the firmware:
// optional spaces and sign, digits, saturated to int16; parsing stops at a malformed field.
Result<AsciiRequest> decode_ascii_request(const uint8_t* data, std::size_t n);

// A reply of one or more lines, each "\r\n"-terminated on the wire.
struct AsciiReply {
  std::vector<std::string> lines;  // without terminators
  std::string letter;              // line 1 up to its first comma ("n", "#w", "z")
  std::vector<int32_t> values;     // integers of a numeric reply (see reply_value_count)
};
Bytes encode(const AsciiReply& rep);
// Rejects bad_format: empty, a line not ended by "\r\n", a non-printable byte, a numeric
// reply with a malformed value or the wrong number of values.
Result<AsciiReply> decode_ascii_reply(const uint8_t* data, std::size_t n);
// One reply line with its terminator already stripped; same checks.
Result<AsciiReply> parse_reply_line(std::string_view line);
// Values of a numeric reply (a c e i m n o q u #w #e: 3 1 2 5 3 8 8 2 3 2 4), else -1.
int reply_value_count(std::string_view letter);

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
  // Streaming (-'s', protocol/serial.md 9): ours from version 1.1 on.
  bool has_streaming() const { return kind == FirmwareKind::Ours && version.rfind("Version 1.0.", 0) != 0; }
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
