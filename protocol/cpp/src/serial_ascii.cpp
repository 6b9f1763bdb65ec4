// e-puck serial codec, client side, ASCII mode: request lines, multi-line replies, the camera
// and watchdog commands, and firmware identification from the V reply (protocol/serial.md).
#include "mas_protocol/serial.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>

namespace mas::serial {
namespace {

Error err(const char* reason, std::string detail) { return Error{reason, std::move(detail)}; }

bool parse_int(std::string_view s, int32_t& out) {
  if (s.empty() || s.size() > 11) return false;
  std::size_t i = (s[0] == '-' || s[0] == '+') ? 1 : 0;
  if (i == s.size()) return false;
  int64_t v = 0;
  for (std::size_t k = i; k < s.size(); ++k) {
    if (s[k] < '0' || s[k] > '9') return false;
    v = v * 10 + (s[k] - '0');
  }
  if (s[0] == '-') v = -v;
  if (v < INT32_MIN || v > INT32_MAX) return false;
  out = static_cast<int32_t>(v);
  return true;
}

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == sep) {
      parts.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  return parts;
}

}  // namespace

// --- ASCII -------------------------------------------------------------------------------------

Bytes encode(const AsciiCommand& cmd) {
  std::string s = cmd.extension ? "#" : "";
  s += cmd.letter;
  for (auto a : cmd.args) s += "," + std::to_string(a);
  s += '\r';
  return Bytes(s.begin(), s.end());
}

Bytes encode(const AsciiRequest& req) {
  Bytes out = req.lead;
  out.insert(out.end(), req.text.begin(), req.text.end());
  out.insert(out.end(), req.term.begin(), req.term.end());
  return out;
}

namespace {

bool is_known_ascii(const AsciiCommand& c) {
  if (c.extension) return c.letter == 'W' || c.letter == 'E';
  return std::string_view("ABCDEFHIJKLMNOPQRSTUV").find(c.letter) != std::string_view::npos;
}

// One argument field as the firmware reads it: spaces, sign, digits, spaces; saturated.
bool parse_field(std::string_view f, int32_t& out) {
  std::size_t i = 0;
  while (i < f.size() && f[i] == ' ') ++i;
  bool neg = false;
  if (i < f.size() && (f[i] == '+' || f[i] == '-')) neg = f[i++] == '-';
  const std::size_t digits = i;
  int64_t v = 0;
  while (i < f.size() && f[i] >= '0' && f[i] <= '9') {
    v = std::min<int64_t>(v * 10 + (f[i] - '0'), 1 << 20);
    ++i;
  }
  if (i == digits) return false;
  while (i < f.size() && f[i] == ' ') ++i;
  if (i != f.size()) return false;
  if (neg) v = -v;
  out = static_cast<int32_t>(std::clamp<int64_t>(v, INT16_MIN, INT16_MAX));
  return true;
}

}  // namespace

Result<AsciiRequest> decode_ascii_request(const uint8_t* data, std::size_t n) {
  AsciiRequest req;
  std::size_t i = 0;
  while (i < n && (data[i] == '\r' || data[i] == '\n' || data[i] == 0)) req.lead.push_back(data[i++]);
  const std::size_t start = i;
  while (i < n && data[i] != '\r' && data[i] != '\n') ++i;
  if (i == start) return err("no_terminator", "no request line");
  if (i == n) return err("no_terminator", "line not ended by CR or LF");
  req.text.assign(reinterpret_cast<const char*>(data + start), i - start);
  for (; i < n; ++i) {
    if (data[i] != '\r' && data[i] != '\n' && data[i] != 0) return err("bad_format", "bytes after the line terminator");
    req.term.push_back(data[i]);
  }
  if (req.text.size() > kMaxLine)
    return err("too_long", "line of " + std::to_string(req.text.size()) + " bytes (at most 63)");
  std::string_view content(req.text);
  content = content.substr(0, content.find('\0'));  // a NUL ends the content, as in C
  if (!content.empty() && content[0] == '#') {
    req.cmd.extension = true;
    content.remove_prefix(1);
  }
  if (content.empty()) return err("bad_command", "empty command");
  req.cmd.letter = static_cast<char>(std::toupper(static_cast<unsigned char>(content[0])));
  if (!is_known_ascii(req.cmd)) return err("bad_command", "unknown command '" + req.cmd.name() + "'");
  if (content.size() > 1 && content[1] == ',') {
    for (auto field : split(content.substr(2), ',')) {
      int32_t v;
      if (!parse_field(field, v)) break;  // this field and the rest take their defaults
      req.cmd.args.push_back(v);
    }
  }
  return req;
}

int reply_value_count(std::string_view letter) {
  static const std::pair<std::string_view, int> table[] = {
      {"a", 3}, {"c", 1}, {"e", 2}, {"i", 5}, {"m", 3}, {"n", 8},
      {"o", 8}, {"q", 2}, {"u", 3}, {"#w", 2}, {"#e", 4}};
  for (const auto& [l, c] : table)
    if (l == letter) return c;
  return -1;
}

Result<AsciiReply> parse_reply_line(std::string_view line) {
  AsciiReply r;
  for (char ch : line)
    if (!std::isprint(static_cast<unsigned char>(ch))) return err("bad_format", "non-printable byte in reply");
  if (line.empty()) return err("bad_format", "empty reply line");
  const std::size_t comma = line.find(',');
  r.letter = std::string(line.substr(0, comma));
  r.lines.emplace_back(line);
  const int count = reply_value_count(r.letter);
  if (count < 0) return r;
  if (comma == std::string_view::npos) return err("bad_format", "'" + r.letter + "' reply without values");
  for (auto part : split(line.substr(comma + 1), ',')) {
    int32_t v;
    if (!parse_int(part, v)) return err("bad_format", "value '" + std::string(part) + "' is not an integer");
    r.values.push_back(v);
  }
  if (r.values.size() != static_cast<std::size_t>(count))
    return err("bad_format", "'" + r.letter + "' reply with " + std::to_string(r.values.size()) +
                                 " values, expected " + std::to_string(count));
  return r;
}

Result<AsciiReply> decode_ascii_reply(const uint8_t* data, std::size_t n) {
  if (n == 0) return err("bad_format", "empty reply");
  std::string_view all(reinterpret_cast<const char*>(data), n);
  AsciiReply rep;
  while (!all.empty()) {
    const std::size_t end = all.find("\r\n");
    if (end == std::string_view::npos) return err("bad_format", "reply line not ended by CR LF");
    const std::string_view line = all.substr(0, end);
    all.remove_prefix(end + 2);
    if (rep.lines.empty()) {
      auto first = parse_reply_line(line);
      if (!first) return first.error();
      rep = std::move(first.value());
      continue;
    }
    for (char ch : line)
      if (!std::isprint(static_cast<unsigned char>(ch))) return err("bad_format", "non-printable byte in reply");
    rep.lines.emplace_back(line);
  }
  return rep;
}

Bytes encode(const AsciiReply& rep) {
  Bytes out;
  for (const auto& l : rep.lines) {
    out.insert(out.end(), l.begin(), l.end());
    out.push_back('\r');
    out.push_back('\n');
  }
  return out;
}

AsciiCommand watchdog_command(uint16_t timeout_ms) { return AsciiCommand{'W', {timeout_ms}, true}; }

std::string reply_prefix(const AsciiCommand& cmd) {
  std::string p = cmd.extension ? "#" : "";
  p += static_cast<char>(std::tolower(static_cast<unsigned char>(cmd.letter)));
  return p;
}

AsciiCommand CameraConfig::command(bool with_origin) const {
  AsciiCommand c{'J', {mode, width, height, zoom}};
  if (with_origin) {
    c.args.push_back(x0);
    c.args.push_back(y0);
  }
  return c;
}

// --- identification ----------------------------------------------------------------------------

const char* to_string(FirmwareKind k) {
  switch (k) {
    case FirmwareKind::Ours: return "epuck-mas";
    case FirmwareKind::GCtronic: return "gctronic";
    case FirmwareKind::Webots: return "webots";
    case FirmwareKind::BTcom: return "btcom";
    default: return "unknown";
  }
}

Result<FirmwareInfo> identify(std::string_view v_line, std::string_view hw_line) {
  if (v_line.size() < 2 || v_line[0] != 'v' || v_line[1] != ',')
    return err("bad_header", "version reply does not start with \"v,\"");
  FirmwareInfo info;
  info.version = std::string(v_line.substr(2));
  const std::string& v = info.version;
  if (v.find("epuck-mas") != std::string::npos) info.kind = FirmwareKind::Ours;
  else if (v.find("(Webots)") != std::string::npos) info.kind = FirmwareKind::Webots;
  else if (v.find("GCtronic") != std::string::npos) info.kind = FirmwareKind::GCtronic;
  else if (v.rfind("Version ", 0) == 0) info.kind = FirmwareKind::BTcom;
  constexpr std::string_view hw_tag = "HW version: ";
  if (hw_line.substr(0, hw_tag.size()) == hw_tag) {
    const std::string digits(hw_line.substr(hw_tag.size()));
    char* end = nullptr;
    errno = 0;
    const unsigned long w = std::strtoul(digits.c_str(), &end, 16);
    if (errno == 0 && end != digits.c_str() && *end == '\0' && w <= 0xFFFF) info.hw = static_cast<uint16_t>(w);
  }
  return info;
}

}  // namespace mas::serial
