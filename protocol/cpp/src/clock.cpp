// Clock-offset payloads (protocol/bus.md, "Clock offset"): little-endian, checked like the bus
// payloads in the order kind, version, size, values.
#include "mas_protocol/clock.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace mas::clock {
namespace {

template <class T>
T get(const std::uint8_t* p) {  // little-endian hosts only, as the bus codec
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <class T>
void put(std::vector<std::uint8_t>& b, T v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  b.insert(b.end(), p, p + sizeof v);
}

// Empty: bad_size; another kind: bad_kind; no version byte: bad_size; version: bad_version;
// size: bad_size. Returns Reason::ok or the reason with `detail` set.
bus::Reason check_header(const std::uint8_t* d, std::size_t n, char kind, std::size_t size, const char* what,
                         std::string& detail) {
  if (n < 1) return detail = std::string(what) + ": empty payload", bus::Reason::bad_size;
  if (static_cast<char>(d[0]) != kind)
    return detail = std::string(what) + ": kind " + std::to_string(d[0]) + ", want '" + kind + "'", bus::Reason::bad_kind;
  if (n < 2) return detail = std::string(what) + ": shorter than its header", bus::Reason::bad_size;
  if (d[1] != kVersion)
    return detail = std::string(what) + ": layout version " + std::to_string(d[1]) + ", want 1", bus::Reason::bad_version;
  if (n != size)
    return detail = std::string(what) + ": " + std::to_string(n) + " bytes, want " + std::to_string(size),
           bus::Reason::bad_size;
  return bus::Reason::ok;
}

void header(std::vector<std::uint8_t>& b, char kind, std::uint16_t robot_id) {
  b.push_back(static_cast<std::uint8_t>(kind));
  b.push_back(kVersion);
  put(b, robot_id);
}

}  // namespace

bus::Decoded<Request> decode_request(const std::uint8_t* d, std::size_t n) {
  bus::Decoded<Request> out;
  out.reason = check_header(d, n, Request::kKind, kRequestSize, "clock request", out.detail);
  if (!out.ok()) return out;
  out.value.robot_id = get<std::uint16_t>(d + 2);
  out.value.seq = get<std::uint32_t>(d + 4);
  out.value.t1 = get<double>(d + 8);
  if (!std::isfinite(out.value.t1)) {
    out.reason = bus::Reason::bad_value;
    out.detail = "clock request: t1 is not finite";
  }
  return out;
}

bus::Decoded<Reply> decode_reply(const std::uint8_t* d, std::size_t n) {
  bus::Decoded<Reply> out;
  out.reason = check_header(d, n, Reply::kKind, kReplySize, "clock reply", out.detail);
  if (!out.ok()) return out;
  Reply& r = out.value;
  r.robot_id = get<std::uint16_t>(d + 2);
  r.seq = get<std::uint32_t>(d + 4);
  r.t1 = get<double>(d + 8);
  r.t2 = get<double>(d + 16);
  r.t3 = get<double>(d + 24);
  if (!std::isfinite(r.t1) || !std::isfinite(r.t2) || !std::isfinite(r.t3)) {
    out.reason = bus::Reason::bad_value;
    out.detail = "clock reply: a time is not finite";
  } else if (r.t3 < r.t2) {
    out.reason = bus::Reason::bad_value;
    out.detail = "clock reply: t3 before t2";
  }
  return out;
}

std::vector<std::uint8_t> encode(const Request& m) {
  if (!std::isfinite(m.t1)) throw std::invalid_argument("clock request: t1 is not finite");
  std::vector<std::uint8_t> b;
  b.reserve(kRequestSize);
  header(b, Request::kKind, m.robot_id);
  put(b, m.seq);
  put(b, m.t1);
  return b;
}

std::vector<std::uint8_t> encode(const Reply& m) {
  if (!std::isfinite(m.t1) || !std::isfinite(m.t2) || !std::isfinite(m.t3) || m.t3 < m.t2)
    throw std::invalid_argument("clock reply: times must be finite with t3 >= t2");
  std::vector<std::uint8_t> b;
  b.reserve(kReplySize);
  header(b, Reply::kKind, m.robot_id);
  put(b, m.seq);
  put(b, m.t1);
  put(b, m.t2);
  put(b, m.t3);
  return b;
}

std::string key_clock(const std::string& prefix, const std::string& role, int id) {
  return prefix + "/clock/" + role + "/" + std::to_string(id);
}

}  // namespace mas::clock
