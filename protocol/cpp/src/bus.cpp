// C++ codec of the Zenoh bus payloads (protocol/bus.md); the checks and their order mirror
// protocol/python/mas_protocol/bus.py so both reject a bad payload with the same reason.
#include "mas_protocol/bus.hpp"

#include <zlib.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>

namespace mas::bus {
namespace {

// Thrown inside this file only; decode() turns it into a DecodeResult.
struct Invalid {
  Reason reason;
  std::string detail;
};

[[noreturn]] void fail(const std::string& detail, Reason reason = Reason::bad_value) {
  throw Invalid{reason, detail};
}

// CHECK(cond, detail[, reason]): the detail string is only built when the check fails.
#define CHECK(cond, ...)      \
  do {                        \
    if (!(cond)) fail(__VA_ARGS__); \
  } while (0)

void finite(const char* what, std::initializer_list<double> values) {
  for (double v : values)
    CHECK(std::isfinite(v), std::string(what) + " is not finite (" + std::to_string(v) + ")");
}

void need_robot(std::uint16_t id) {
  CHECK(id != kNoRobot, "robot_id 0xFFFF where a robot is required");
}

// Little-endian reader over a payload whose size the caller has already checked.
class Reader {
 public:
  Reader(const std::uint8_t* p, std::size_t off) : p_(p), off_(off) {}
  std::uint8_t u8() { return p_[off_++]; }
  std::uint16_t u16() {
    std::uint16_t v = static_cast<std::uint16_t>(p_[off_] | (p_[off_ + 1] << 8));
    off_ += 2;
    return v;
  }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | p_[off_ + i];
    off_ += 4;
    return v;
  }
  std::uint64_t u64() {
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p_[off_ + i];
    off_ += 8;
    return v;
  }
  std::int16_t i16() { return static_cast<std::int16_t>(u16()); }
  float f32() {
    std::uint32_t u = u32();
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  double f64() {
    std::uint64_t u = u64();
    double d;
    std::memcpy(&d, &u, 8);
    return d;
  }
  void skip(std::size_t n) { off_ += n; }

 private:
  const std::uint8_t* p_;
  std::size_t off_;
};

class Writer {
 public:
  Writer(char kind, std::uint16_t robot_id, std::uint32_t epoch) {
    u8(static_cast<std::uint8_t>(kind));
    u8(kVersion);
    u16(robot_id);
    u32(epoch);
  }
  void u8(std::uint8_t v) { b_.push_back(v); }
  void u16(std::uint16_t v) { put(v, 2); }
  void u32(std::uint32_t v) { put(v, 4); }
  void i16(std::int16_t v) { u16(static_cast<std::uint16_t>(v)); }
  void f32(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    put(u, 4);
  }
  void f64(double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, 8);
    put(u, 8);
  }
  void zeros(std::size_t n) { b_.insert(b_.end(), n, 0); }
  void bytes(const std::uint8_t* p, std::size_t n) { b_.insert(b_.end(), p, p + n); }
  std::vector<std::uint8_t> take() { return std::move(b_); }

 private:
  void put(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t> b_;
};

void size_is(std::size_t size, std::size_t want, const char* what) {
  CHECK(size == want, std::string(what) + " is " + std::to_string(size) + " bytes, want " +
                          std::to_string(want), Reason::bad_size);
}

// ---- validation shared by encode and decode (same order as bus.py's _validate)
void validate(const Pose& m) {
  need_robot(m.robot_id);
  finite("pose", {m.source_time, m.stamp, m.x, m.z, m.heading});
}

void validate(const MapMsg& m) {
  finite("map", {m.stamp, m.cell_size, m.origin_x, m.origin_z, m.explored_fraction});
  CHECK(m.cell_size > 0, "cell_size <= 0");
  CHECK(m.explored_fraction >= 0 && m.explored_fraction <= 1, "explored_fraction outside 0..1");
  CHECK(m.encoding == ENCODING_RAW || m.encoding == ENCODING_ZLIB,
        "encoding " + std::to_string(m.encoding));
  CHECK(m.rows > 0 && m.cols > 0, "empty map");
  std::size_t cells = std::size_t(m.rows) * m.cols;
  CHECK(cells <= kMaxMapCells, std::to_string(m.rows) + " x " + std::to_string(m.cols) +
                                   " cells exceed the limit", Reason::bad_size);
  CHECK(m.occupancy.size() == cells, "occupancy plane has the wrong size", Reason::bad_size);
  CHECK(!m.visits || m.visits->size() == cells, "visit plane has the wrong size",
        Reason::bad_size);
  CHECK(std::memchr(m.occupancy.data(), 255, m.occupancy.size()) == nullptr,
        "occupancy value 255");
}

void validate(const MapRequest& m) {
  CHECK(m.planes <= 3, "planes " + std::to_string(m.planes) + " (bits 0 and 1 only)");
}

void validate(const Observation& m) {
  need_robot(m.robot_id);
  finite("stamp", {m.stamp});
  CHECK(m.entries.size() <= kMaxObsEntries, std::to_string(m.entries.size()) + " entries",
        Reason::bad_size);
  for (std::size_t i = 0; i < m.entries.size(); ++i) {
    const ObsEntry& e = m.entries[i];
    std::string at = "entry " + std::to_string(i) + ": ";
    CHECK(e.sensor >= SENSOR_PROX && e.sensor <= SENSOR_FREE,
          at + "sensor " + std::to_string(e.sensor));
    CHECK(e.index <= (e.sensor == SENSOR_PROX ? 7 : 0), at + "index " + std::to_string(e.index));
    finite("entry", {e.x, e.z});
  }
}

void validate(const Telemetry& m) {
  need_robot(m.robot_id);
  finite("telemetry", {m.stamp, m.dist_left, m.dist_right, m.heading_cmd, m.heading,
                       m.path_length});
  CHECK(m.mode <= MODE_ESCAPE, "mode " + std::to_string(m.mode));
  CHECK(m.link <= LINK_RECONNECTING, "link " + std::to_string(m.link));
  CHECK(m.stop_reason <= 15, "stop_reason bits " + std::to_string(m.stop_reason));
}

void validate(const Heartbeat& m) {
  finite("stamp", {m.stamp});
  CHECK(m.role >= ROLE_AGENT && m.role <= ROLE_CLI, "role " + std::to_string(m.role));
  CHECK(m.state <= STATE_STOPPING, "state " + std::to_string(m.state));
}

// Strict UTF-8 (no overlongs, surrogates or code points above U+10FFFF), as Python decodes.
bool valid_utf8(const std::string& s) {
  std::size_t i = 0, n = s.size();
  while (i < n) {
    unsigned char c = static_cast<unsigned char>(s[i]);
    std::size_t len;
    std::uint32_t cp;
    if (c < 0x80) { ++i; continue; }
    if (c >= 0xC2 && c <= 0xDF) { len = 2; cp = c & 0x1F; }
    else if (c >= 0xE0 && c <= 0xEF) { len = 3; cp = c & 0x0F; }
    else if (c >= 0xF0 && c <= 0xF4) { len = 4; cp = c & 0x07; }
    else return false;
    if (i + len > n) return false;
    for (std::size_t k = 1; k < len; ++k) {
      unsigned char cc = static_cast<unsigned char>(s[i + k]);
      if ((cc & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (cc & 0x3F);
    }
    if ((len == 3 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF))) ||
        (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)))
      return false;
    i += len;
  }
  return true;
}

void validate(const Event& m) {
  finite("event", {m.stamp, m.mission_time, m.explored_fraction});
  CHECK(m.explored_fraction >= 0 && m.explored_fraction <= 1, "explored_fraction outside 0..1");
  CHECK(m.event >= EVENT_START && m.event <= EVENT_CAMERA_OFF,
        "event " + std::to_string(m.event));
  CHECK(m.reason.size() <= kMaxReasonBytes, "reason longer than 255 bytes", Reason::bad_size);
  CHECK(valid_utf8(m.reason), "reason is not UTF-8");
}

void validate(const TrackingStatus& m) {
  need_robot(m.robot_id);
  finite("tracking", {m.stamp, m.rate_hz, m.age});
  CHECK(m.state <= TRACK_RATE, "state " + std::to_string(m.state));
}

void validate(const ObsAck& m) {
  need_robot(m.robot_id);
  finite("stamp", {m.stamp});
}

// ---- decoders of the body after the 8-byte header (the caller sets the epoch)
Pose decode_pose(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  size_is(n, 44, "pose");
  Reader r(p, 8);
  Pose m;
  m.robot_id = id;
  m.seq = r.u32();
  m.source_time = r.f64();
  m.stamp = r.f64();
  m.x = r.f32();
  m.z = r.f32();
  m.heading = r.f32();
  m.tracking_valid = (r.u8() & 1) != 0;
  return m;
}

// Inflate exactly `want` bytes; at most want + 1 are ever produced (no zlib bomb).
std::vector<std::uint8_t> inflate_planes(const std::uint8_t* p, std::size_t n, std::size_t want) {
  CHECK(n <= std::numeric_limits<uInt>::max(), "zlib data too large", Reason::bad_size);
  std::vector<std::uint8_t> out(want + 1);
  z_stream s{};
  CHECK(inflateInit(&s) == Z_OK, "zlib init failed");
  s.next_in = const_cast<Bytef*>(p);
  s.avail_in = static_cast<uInt>(n);
  s.next_out = out.data();
  s.avail_out = static_cast<uInt>(out.size());
  int ret = inflate(&s, Z_FINISH);
  std::size_t produced = s.total_out;
  std::size_t left_in = s.avail_in;
  const char* msg = s.msg;
  inflateEnd(&s);
  CHECK(ret != Z_DATA_ERROR && ret != Z_NEED_DICT && ret != Z_STREAM_ERROR && ret != Z_MEM_ERROR,
        std::string("corrupt zlib data: ") + (msg ? msg : "?"));
  CHECK(produced <= want, "zlib data inflates beyond " + std::to_string(want) + " bytes",
        Reason::bad_size);
  CHECK(ret == Z_STREAM_END, "truncated zlib data");
  CHECK(left_in == 0, std::to_string(left_in) + " bytes after the zlib stream", Reason::bad_size);
  out.resize(produced);
  return out;
}

MapMsg decode_map(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  CHECK(n >= 52, "map is " + std::to_string(n) + " bytes, want at least 52", Reason::bad_size);
  Reader r(p, 8);
  MapMsg m;
  m.seq = r.u32();
  m.stamp = r.f64();
  m.rows = r.u16();
  m.cols = r.u16();
  m.cell_size = r.f32();
  m.origin_x = r.f32();
  m.origin_z = r.f32();
  m.coverage_count = r.u16();
  m.encoding = r.u8();
  std::uint8_t planes = r.u8();
  m.explored_fraction = r.f32();
  m.step = r.u32();
  std::uint32_t data_len = r.u32();
  CHECK(id == kNoRobot, "map robot_id " + std::to_string(id) + ", want 0xFFFF");
  CHECK(data_len == n - 52, "data_len " + std::to_string(data_len) + " but " +
                                std::to_string(n - 52) + " bytes follow", Reason::bad_size);
  CHECK(planes == 1 || planes == 3, "planes " + std::to_string(planes));
  CHECK(m.encoding == ENCODING_RAW || m.encoding == ENCODING_ZLIB,
        "encoding " + std::to_string(m.encoding));
  std::size_t cells = std::size_t(m.rows) * m.cols;
  CHECK(cells > 0 && cells <= kMaxMapCells,
        std::to_string(m.rows) + " x " + std::to_string(m.cols) + " cells", Reason::bad_size);
  std::size_t want = cells * ((planes & PLANE_VISITS) ? 2 : 1);
  const std::uint8_t* data = p + 52;
  std::size_t len = n - 52;
  std::vector<std::uint8_t> inflated;
  if (m.encoding == ENCODING_ZLIB) {
    inflated = inflate_planes(data, len, want);
    data = inflated.data();
    len = inflated.size();
  }
  CHECK(len == want, "planes hold " + std::to_string(len) + " bytes, want " +
                         std::to_string(want), Reason::bad_size);
  m.occupancy.assign(data, data + cells);
  if (planes & PLANE_VISITS) m.visits.emplace(data + cells, data + 2 * cells);
  return m;
}

MapRequest decode_map_request(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  size_is(n, 12, "map request");
  return MapRequest{id, p[8]};
}

Observation decode_obs(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  CHECK(n >= 20 && (n - 20) % 12 == 0,
        "observation is " + std::to_string(n) + " bytes, want 20 + 12 * count", Reason::bad_size);
  std::size_t count = (n - 20) / 12;
  CHECK(count <= kMaxObsEntries, std::to_string(count) + " entries, at most 256",
        Reason::bad_size);
  Reader r(p, 8);
  Observation m;
  m.robot_id = id;
  m.seq = r.u32();
  m.stamp = r.f64();
  m.entries.resize(count);
  for (ObsEntry& e : m.entries) {
    e.sensor = r.u8();
    e.index = r.u8();
    r.skip(2);
    e.x = r.f32();
    e.z = r.f32();
  }
  return m;
}

Telemetry decode_telemetry(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  size_is(n, 68, "telemetry");
  Reader r(p, 8);
  Telemetry m;
  m.robot_id = id;
  m.seq = r.u32();
  m.stamp = r.f64();
  m.dist_left = r.f32();
  m.dist_right = r.f32();
  m.heading_cmd = r.f32();
  m.heading = r.f32();
  m.speed_left = r.i16();
  m.speed_right = r.i16();
  m.mode = r.u8();
  m.link = r.u8();
  m.stop_reason = r.u16();
  m.steps = r.u32();
  m.prox_detections = r.u32();
  m.image_detections = r.u32();
  m.images = r.u32();
  m.link_errors = r.u32();
  m.path_length = r.f32();
  return m;
}

Heartbeat decode_heartbeat(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  size_is(n, 28, "heartbeat");
  Reader r(p, 8);
  Heartbeat m;
  m.robot_id = id;
  m.seq = r.u32();
  m.stamp = r.f64();
  m.role = r.u8();
  m.state = r.u8();
  r.skip(2);
  m.uptime_ms = r.u32();
  return m;
}

Event decode_event(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  CHECK(n >= 36, "event is " + std::to_string(n) + " bytes, want at least 36", Reason::bad_size);
  Reader r(p, 8);
  Event m;
  m.robot_id = id;
  m.seq = r.u32();
  m.stamp = r.f64();
  m.mission_time = r.f64();
  m.explored_fraction = r.f32();
  m.event = r.u8();
  r.skip(1);
  std::size_t len = r.u16();
  CHECK(len <= kMaxReasonBytes, "reason_len " + std::to_string(len) + ", at most 255",
        Reason::bad_size);
  CHECK(n == 36 + len, "event is " + std::to_string(n) + " bytes, reason_len says " +
                           std::to_string(36 + len), Reason::bad_size);
  m.reason.assign(reinterpret_cast<const char*>(p + 36), len);
  return m;
}

TrackingStatus decode_tracking(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  size_is(n, 36, "tracking status");
  Reader r(p, 8);
  TrackingStatus m;
  m.robot_id = id;
  m.seq = r.u32();
  m.stamp = r.f64();
  m.rate_hz = r.f32();
  m.age = r.f32();
  m.state = r.u8();
  r.skip(3);
  m.rejected = r.u32();
  return m;
}

ObsAck decode_obs_ack(const std::uint8_t* p, std::size_t n, std::uint16_t id) {
  size_is(n, 60, "observation ack");
  Reader r(p, 8);
  ObsAck m;
  m.robot_id = id;
  m.seq = r.u32();
  m.stamp = r.f64();
  m.obs_epoch = r.u32();
  m.next_seq = r.u32();
  for (auto& b : m.acked) b = r.u8();
  return m;
}

template <class T>
Message finish(T m, std::uint32_t epoch) {
  m.epoch = epoch;
  validate(m);
  return Message(std::move(m));
}

bool known_kind(char k) {
  return k == 'P' || k == 'M' || k == 'Q' || k == 'O' || k == 'T' || k == 'H' || k == 'E' ||
         k == 'S' || k == 'A';
}

template <class T>
void checked(const T& m) {
  try {
    validate(m);
  } catch (const Invalid& e) {
    throw std::invalid_argument(std::string("cannot encode '") + T::kKind + "': " + e.detail);
  }
}

}  // namespace

std::uint32_t new_epoch() {
  std::random_device rd;
  std::uint32_t e = 0;
  while (e == 0) e = static_cast<std::uint32_t>(rd());
  return e;
}

std::uint32_t process_epoch() {
  static const std::uint32_t epoch = new_epoch();
  return epoch;
}

const char* reason_name(Reason r) {
  switch (r) {
    case Reason::ok: return "ok";
    case Reason::bad_kind: return "bad_kind";
    case Reason::bad_version: return "bad_version";
    case Reason::bad_size: return "bad_size";
    case Reason::bad_value: return "bad_value";
  }
  return "?";
}

char kind_of_name(const std::string& full) {
  std::string name = full.rfind("bus.", 0) == 0 ? full.substr(4) : full;
  if (name == "pose") return 'P';
  if (name == "map") return 'M';
  if (name == "map_request") return 'Q';
  if (name == "obs") return 'O';
  if (name == "telemetry") return 'T';
  if (name == "heartbeat") return 'H';
  if (name == "event") return 'E';
  if (name == "tracking") return 'S';
  if (name == "obs_ack") return 'A';
  return 0;
}

DecodeResult decode(const std::uint8_t* p, std::size_t n, char expect) {
  DecodeResult out;
  try {
    CHECK(n >= 1, "empty payload", Reason::bad_size);
    char kind = static_cast<char>(p[0]);
    CHECK(known_kind(kind) && (expect == 0 || kind == expect),
          "kind " + std::to_string(p[0]) + (expect ? std::string(", want ") + expect : ""),
          Reason::bad_kind);
    CHECK(n >= 2, "payload shorter than its header", Reason::bad_size);
    CHECK(p[1] == kVersion, "layout version " + std::to_string(p[1]) + ", want 2" +
                                (p[1] == 1 ? std::string(" (version 1 has no sender epoch: that "
                                                         "sender predates protocol/bus.md layout 2)")
                                           : std::string()),
          Reason::bad_version);
    CHECK(n >= kHeaderSize, "payload shorter than its header", Reason::bad_size);
    std::uint16_t id = static_cast<std::uint16_t>(p[2] | (p[3] << 8));
    std::uint32_t epoch = Reader(p, 4).u32();
    switch (kind) {
      case 'P': out.message = finish(decode_pose(p, n, id), epoch); break;
      case 'M': out.message = finish(decode_map(p, n, id), epoch); break;
      case 'Q': out.message = finish(decode_map_request(p, n, id), epoch); break;
      case 'O': out.message = finish(decode_obs(p, n, id), epoch); break;
      case 'T': out.message = finish(decode_telemetry(p, n, id), epoch); break;
      case 'H': out.message = finish(decode_heartbeat(p, n, id), epoch); break;
      case 'E': out.message = finish(decode_event(p, n, id), epoch); break;
      case 'A': out.message = finish(decode_obs_ack(p, n, id), epoch); break;
      default: out.message = finish(decode_tracking(p, n, id), epoch); break;
    }
  } catch (const Invalid& e) {
    out.reason = e.reason;
    out.detail = e.detail;
  } catch (const std::exception& e) {  // allocation failure: reject, never propagate
    out.reason = Reason::bad_value;
    out.detail = std::string("decoder failure: ") + e.what();
  }
  return out;
}

std::vector<std::uint8_t> encode(const Pose& m) {
  checked(m);
  Writer w('P', m.robot_id, m.epoch);
  w.u32(m.seq);
  w.f64(m.source_time);
  w.f64(m.stamp);
  w.f32(m.x);
  w.f32(m.z);
  w.f32(m.heading);
  w.u8(m.tracking_valid ? 1 : 0);
  w.zeros(3);
  return w.take();
}

std::vector<std::uint8_t> encode(const MapMsg& m) {
  checked(m);
  std::vector<std::uint8_t> planes(m.occupancy);
  if (m.visits) planes.insert(planes.end(), m.visits->begin(), m.visits->end());
  std::vector<std::uint8_t> packed;
  const std::vector<std::uint8_t>* data = &planes;
  if (m.encoding == ENCODING_ZLIB) {
    uLongf len = compressBound(static_cast<uLong>(planes.size()));
    packed.resize(len);
    if (compress2(packed.data(), &len, planes.data(), static_cast<uLong>(planes.size()),
                  kZlibLevel) != Z_OK)
      throw std::runtime_error("zlib compress failed");
    packed.resize(len);
    data = &packed;
  }
  Writer w('M', kNoRobot, m.epoch);
  w.u32(m.seq);
  w.f64(m.stamp);
  w.u16(m.rows);
  w.u16(m.cols);
  w.f32(m.cell_size);
  w.f32(m.origin_x);
  w.f32(m.origin_z);
  w.u16(m.coverage_count);
  w.u8(m.encoding);
  w.u8(m.planes());
  w.f32(m.explored_fraction);
  w.u32(m.step);
  w.u32(static_cast<std::uint32_t>(data->size()));
  w.bytes(data->data(), data->size());
  return w.take();
}

std::vector<std::uint8_t> encode(const MapRequest& m) {
  checked(m);
  Writer w('Q', m.robot_id, m.epoch);
  w.u8(m.planes);
  w.zeros(3);
  return w.take();
}

std::vector<std::uint8_t> encode(const Observation& m) {
  checked(m);
  Writer w('O', m.robot_id, m.epoch);
  w.u32(m.seq);
  w.f64(m.stamp);
  for (const ObsEntry& e : m.entries) {
    w.u8(e.sensor);
    w.u8(e.index);
    w.zeros(2);
    w.f32(e.x);
    w.f32(e.z);
  }
  return w.take();
}

std::vector<std::uint8_t> encode(const Telemetry& m) {
  checked(m);
  Writer w('T', m.robot_id, m.epoch);
  w.u32(m.seq);
  w.f64(m.stamp);
  w.f32(m.dist_left);
  w.f32(m.dist_right);
  w.f32(m.heading_cmd);
  w.f32(m.heading);
  w.i16(m.speed_left);
  w.i16(m.speed_right);
  w.u8(m.mode);
  w.u8(m.link);
  w.u16(m.stop_reason);
  w.u32(m.steps);
  w.u32(m.prox_detections);
  w.u32(m.image_detections);
  w.u32(m.images);
  w.u32(m.link_errors);
  w.f32(m.path_length);
  return w.take();
}

std::vector<std::uint8_t> encode(const Heartbeat& m) {
  checked(m);
  Writer w('H', m.robot_id, m.epoch);
  w.u32(m.seq);
  w.f64(m.stamp);
  w.u8(m.role);
  w.u8(m.state);
  w.zeros(2);
  w.u32(m.uptime_ms);
  return w.take();
}

std::vector<std::uint8_t> encode(const Event& m) {
  checked(m);
  Writer w('E', m.robot_id, m.epoch);
  w.u32(m.seq);
  w.f64(m.stamp);
  w.f64(m.mission_time);
  w.f32(m.explored_fraction);
  w.u8(m.event);
  w.zeros(1);
  w.u16(static_cast<std::uint16_t>(m.reason.size()));
  w.bytes(reinterpret_cast<const std::uint8_t*>(m.reason.data()), m.reason.size());
  return w.take();
}

std::vector<std::uint8_t> encode(const TrackingStatus& m) {
  checked(m);
  Writer w('S', m.robot_id, m.epoch);
  w.u32(m.seq);
  w.f64(m.stamp);
  w.f32(m.rate_hz);
  w.f32(m.age);
  w.u8(m.state);
  w.zeros(3);
  w.u32(m.rejected);
  return w.take();
}

std::vector<std::uint8_t> encode(const ObsAck& m) {
  checked(m);
  Writer w('A', m.robot_id, m.epoch);
  w.u32(m.seq);
  w.f64(m.stamp);
  w.u32(m.obs_epoch);
  w.u32(m.next_seq);
  w.bytes(m.acked.data(), m.acked.size());
  return w.take();
}

bool ObsAck::covers(std::uint32_t e, std::uint32_t s) const {
  if (e != obs_epoch) return false;
  std::uint32_t behind = next_seq - s;  // modulo 2^32
  if (behind >= 1 && behind < (1u << 31)) return true;
  std::uint32_t i = s - next_seq - 1;
  return i < kAckWindow && ((acked[i / 8] >> (i % 8)) & 1) != 0;
}

std::vector<std::uint8_t> encode(const Message& m) {
  return std::visit([](const auto& v) { return encode(v); }, m);
}

std::uint8_t quantise(float p) {
  if (std::isnan(p)) return 127;
  double c = p < 0 ? 0.0 : (p > 1 ? 1.0 : static_cast<double>(p));
  return static_cast<std::uint8_t>(std::floor(c * 254.0 + 0.5));
}

float dequantise(std::uint8_t q) { return static_cast<float>(q) / 254.0f; }

namespace {
std::string join(const std::string& prefix, const std::string& rest) {
  std::string p = prefix;
  while (!p.empty() && p.back() == '/') p.pop_back();
  if (p.empty()) throw std::invalid_argument("empty bus prefix");
  return p + "/" + rest;
}
}  // namespace

std::string key_pose(const std::string& prefix, const std::string& id) {
  return join(prefix, "pose/" + id);
}
std::string key_pose(const std::string& prefix, std::uint16_t id) {
  return key_pose(prefix, std::to_string(id));
}
std::string key_map(const std::string& prefix) { return join(prefix, "map"); }
std::string key_map_current(const std::string& prefix) { return join(prefix, "map/current"); }
std::string key_obs(const std::string& prefix, const std::string& id) {
  return join(prefix, "obs/" + id);
}
std::string key_obs(const std::string& prefix, std::uint16_t id) {
  return key_obs(prefix, std::to_string(id));
}
std::string key_telemetry(const std::string& prefix, std::uint16_t id) {
  return join(prefix, "telemetry/" + std::to_string(id));
}
std::string key_heartbeat(const std::string& prefix, const std::string& role, unsigned id) {
  if (role != "agent" && role != "server" && role != "bridge" && role != "hil" && role != "cli")
    throw std::invalid_argument("unknown heartbeat role '" + role + "'");
  return join(prefix, "heartbeat/" + role + "/" + std::to_string(id));
}
std::string key_event(const std::string& prefix) { return join(prefix, "event"); }
std::string key_event_last(const std::string& prefix) { return join(prefix, "event/last"); }
std::string key_event_agent(const std::string& prefix, const std::string& id) {
  return join(prefix, "event/agent/" + id);
}
std::string key_event_agent(const std::string& prefix, std::uint16_t id) {
  return key_event_agent(prefix, std::to_string(id));
}
std::string key_tracking(const std::string& prefix, std::uint16_t id) {
  return join(prefix, "tracking/" + std::to_string(id));
}

std::string key_obs_ack(const std::string& prefix, std::uint16_t id) {
  return join(prefix, "ack/obs/" + std::to_string(id));
}

}  // namespace mas::bus
