// C++ codec of the Zenoh bus payloads (protocol/bus.md, layout version 2). Structs mirror
// protocol/python/mas_protocol/bus.py; decode never throws and reports a reason instead.
// Every payload carries its sender's epoch (8-byte header: kind, version, robot_id, epoch); a
// message built without one gets process_epoch(), chosen once per process.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace mas::bus {

constexpr std::uint8_t kVersion = 2;
constexpr std::size_t kHeaderSize = 8;

// A fresh sender epoch: 32 random bits, never 0.
std::uint32_t new_epoch();
// The epoch of this process, chosen on first use (the default of every message's epoch).
std::uint32_t process_epoch();
constexpr std::uint16_t kNoRobot = 0xFFFF;
constexpr std::size_t kMaxMapCells = 2048u * 2048u;
constexpr std::size_t kMaxObsEntries = 256;
constexpr std::size_t kMaxReasonBytes = 255;
constexpr int kZlibLevel = 1;  // part of the golden bytes; any valid zlib stream decodes

enum class Reason : std::uint8_t { ok, bad_kind, bad_version, bad_size, bad_value };
// "ok", "bad_kind", ... (the names protocol/bus.md counts rejections by).
const char* reason_name(Reason r);

enum : std::uint8_t { SENSOR_PROX = 1, SENSOR_CAMERA = 2, SENSOR_FREE = 3 };
enum : std::uint8_t { EVENT_START = 1, EVENT_COMPLETE = 2, EVENT_ABORT = 3,
                      EVENT_ROBOT_DROPPED = 4, EVENT_ESCAPE = 5, EVENT_CAMERA_OFF = 6 };
enum : std::uint8_t { MODE_IDLE = 0, MODE_PLANNER = 1, MODE_AVOID = 2, MODE_SAFETY_STOP = 3,
                      MODE_DONE = 4, MODE_ESCAPE = 5 };
enum : std::uint8_t { LINK_DOWN = 0, LINK_UP = 1, LINK_RECONNECTING = 2 };
enum : std::uint16_t { STOP_POSE_STALE = 1, STOP_LINK_DOWN = 2, STOP_RUN_COMPLETE = 4,
                       STOP_NO_MAP = 8 };
enum : std::uint8_t { ROLE_AGENT = 1, ROLE_SERVER = 2, ROLE_BRIDGE = 3, ROLE_HIL = 4,
                      ROLE_CLI = 5 };
enum : std::uint8_t { STATE_STARTING = 0, STATE_RUNNING = 1, STATE_DEGRADED = 2,
                      STATE_STOPPING = 3 };
enum : std::uint8_t { TRACK_OK = 0, TRACK_STALE = 1, TRACK_UNTRACKED = 2, TRACK_NEVER_SEEN = 3,
                      TRACK_RATE = 4 };
enum : std::uint8_t { ENCODING_RAW = 0, ENCODING_ZLIB = 1 };
enum : std::uint8_t { PLANE_OCCUPANCY = 1, PLANE_VISITS = 2 };

// Tracked pose (kind P, 44 bytes): x, z cm arena frame; heading rad in [-pi, pi);
// source_time s on the mocap clock; stamp s on the mission clock. robot_id 0..65534.
struct Pose {
  static constexpr char kKind = 'P';
  std::uint16_t robot_id = 0;
  std::uint32_t seq = 0;
  double source_time = 0, stamp = 0;
  float x = 0, z = 0, heading = 0;
  bool tracking_valid = false;
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// Shared occupancy map (kind M, 52 + data bytes). rows cells along x, cols along z; planes
// row-major (i * cols + j), occupancy 0..254 (see quantise), visits saturated at 255.
struct MapMsg {
  static constexpr char kKind = 'M';
  std::uint32_t seq = 0;
  double stamp = 0;
  std::uint16_t rows = 0, cols = 0;
  float cell_size = 1, origin_x = 0, origin_z = 0;  // cm
  std::uint16_t coverage_count = 0;
  float explored_fraction = 0;  // 0..1
  std::uint32_t step = 0;
  std::vector<std::uint8_t> occupancy;                // rows * cols
  std::optional<std::vector<std::uint8_t>> visits;  // rows * cols when present
  std::uint8_t encoding = ENCODING_ZLIB;
  std::uint8_t planes() const { return visits ? PLANE_OCCUPANCY | PLANE_VISITS : PLANE_OCCUPANCY; }
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// Optional payload of a query on <p>/map/current (kind Q, 12 bytes); planes bit1 = visits.
struct MapRequest {
  static constexpr char kKind = 'Q';
  std::uint16_t robot_id = kNoRobot;
  std::uint8_t planes = PLANE_VISITS;
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// One sensed cell: sensor SENSOR_*, index (IR 0..7, camera and free 0), x, z cm arena frame.
struct ObsEntry {
  std::uint8_t sensor = SENSOR_PROX;
  std::uint8_t index = 0;
  float x = 0, z = 0;
};

// Observations of one agent in one control step (kind O, 20 + 12 * count bytes, count <= 256).
struct Observation {
  static constexpr char kKind = 'O';
  std::uint16_t robot_id = 0;
  std::uint32_t seq = 0;
  double stamp = 0;
  std::vector<ObsEntry> entries;
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// One control step of one agent (kind T, 68 bytes): distances cm, headings rad, speeds steps/s.
struct Telemetry {
  static constexpr char kKind = 'T';
  std::uint16_t robot_id = 0;
  std::uint32_t seq = 0;
  double stamp = 0;
  float dist_left = 0, dist_right = 0, heading_cmd = 0, heading = 0;
  std::int16_t speed_left = 0, speed_right = 0;
  std::uint8_t mode = MODE_IDLE;      // MODE_*
  std::uint8_t link = LINK_DOWN;      // LINK_*
  std::uint16_t stop_reason = 0;      // STOP_* bits
  std::uint32_t steps = 0, prox_detections = 0, image_detections = 0, images = 0,
                link_errors = 0;
  float path_length = 0;  // cm
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// Liveness of one process (kind H, 28 bytes).
struct Heartbeat {
  static constexpr char kKind = 'H';
  std::uint16_t robot_id = kNoRobot;
  std::uint32_t seq = 0;
  double stamp = 0;
  std::uint8_t role = ROLE_AGENT;      // ROLE_*
  std::uint8_t state = STATE_STARTING;  // STATE_*
  std::uint32_t uptime_ms = 0;
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// Run lifecycle event (kind E, 36 + reason bytes); reason UTF-8, at most 255 bytes.
struct Event {
  static constexpr char kKind = 'E';
  std::uint16_t robot_id = kNoRobot;  // the dropped robot, else kNoRobot
  std::uint32_t seq = 0;
  double stamp = 0;
  double mission_time = 0;  // s since the start event
  float explored_fraction = 0;
  std::uint8_t event = EVENT_START;  // EVENT_*
  std::string reason;
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// Tracking health of one body (kind S, 36 bytes).
struct TrackingStatus {
  static constexpr char kKind = 'S';
  std::uint16_t robot_id = 0;
  std::uint32_t seq = 0;
  double stamp = 0;
  float rate_hz = 0;  // over the last second
  float age = 0;      // s since the last valid pose
  std::uint8_t state = TRACK_OK;  // TRACK_*
  std::uint32_t rejected = 0;
  std::uint32_t epoch = process_epoch();  // sender incarnation (header); last, so {} init keeps working
};

// The state server's acknowledgement of one robot's observations (kind A, 60 bytes): every seq
// of the agent epoch obs_epoch before next_seq has been applied and journaled, and so has seq
// next_seq + 1 + i for each bit i set in acked (byte i / 8, bit i % 8).
constexpr std::size_t kAckWindow = 256;
struct ObsAck {
  static constexpr char kKind = 'A';
  std::uint16_t robot_id = 0;  // the robot acknowledged
  std::uint32_t seq = 0;
  double stamp = 0;
  std::uint32_t obs_epoch = 0;
  std::uint32_t next_seq = 0;
  std::array<std::uint8_t, kAckWindow / 8> acked{};
  std::uint32_t epoch = process_epoch();  // the state server's incarnation (header)
  // Whether this acknowledges observation (obs_epoch, seq).
  bool covers(std::uint32_t obs_epoch_, std::uint32_t seq_) const;
};

using Message = std::variant<Pose, MapMsg, MapRequest, Observation, Telemetry, Heartbeat, Event,
                             TrackingStatus, ObsAck>;

// Outcome of a decode: `message` is meaningful only when ok().
struct DecodeResult {
  Message message;
  Reason reason = Reason::ok;
  std::string detail;
  bool ok() const { return reason == Reason::ok; }
};

template <class T>
struct Decoded {
  T value{};
  Reason reason = Reason::ok;
  std::string detail;
  bool ok() const { return reason == Reason::ok; }
};

// Kind letter of a payload name as the vector files spell it ("pose", "bus.pose", "map",
// "map_request", "obs", "telemetry", "heartbeat", "event", "tracking", "obs_ack"); 0 if unknown.
char kind_of_name(const std::string& name);

// Decode one payload. expect_kind != 0 makes any other kind bad_kind. Never throws.
DecodeResult decode(const std::uint8_t* data, std::size_t size, char expect_kind = 0);
inline DecodeResult decode(const std::vector<std::uint8_t>& b, char expect_kind = 0) {
  return decode(b.data(), b.size(), expect_kind);
}

template <class T>
Decoded<T> decode_as(const std::uint8_t* data, std::size_t size) {
  DecodeResult r = decode(data, size, T::kKind);
  Decoded<T> out;
  out.reason = r.reason;
  out.detail = std::move(r.detail);
  if (r.ok()) out.value = std::move(std::get<T>(r.message));
  return out;
}
template <class T>
Decoded<T> decode_as(const std::vector<std::uint8_t>& b) {
  return decode_as<T>(b.data(), b.size());
}

// Encoders; throw std::invalid_argument for a message decoders would reject (non-finite
// float, value out of its range, plane of the wrong size, reason too long, ...).
std::vector<std::uint8_t> encode(const Pose& m);
std::vector<std::uint8_t> encode(const MapMsg& m);
std::vector<std::uint8_t> encode(const MapRequest& m);
std::vector<std::uint8_t> encode(const Observation& m);
std::vector<std::uint8_t> encode(const Telemetry& m);
std::vector<std::uint8_t> encode(const Heartbeat& m);
std::vector<std::uint8_t> encode(const Event& m);
std::vector<std::uint8_t> encode(const TrackingStatus& m);
std::vector<std::uint8_t> encode(const ObsAck& m);
std::vector<std::uint8_t> encode(const Message& m);

// Occupancy probability 0..1 -> map byte round(p * 254) (half away from zero, clipped);
// NaN maps to 127 (unknown). And back: q / 254.
std::uint8_t quantise(float p);
float dequantise(std::uint8_t q);

// Key expressions under a prefix (default "mas"); ids are numbers or "*" wildcards.
std::string key_pose(const std::string& prefix, const std::string& robot_id);
std::string key_pose(const std::string& prefix, std::uint16_t robot_id);
std::string key_map(const std::string& prefix);
std::string key_map_current(const std::string& prefix);
std::string key_obs(const std::string& prefix, std::uint16_t robot_id);
std::string key_obs(const std::string& prefix, const std::string& robot_id);
std::string key_telemetry(const std::string& prefix, std::uint16_t robot_id);
std::string key_heartbeat(const std::string& prefix, const std::string& role, unsigned id);
std::string key_event(const std::string& prefix);
std::string key_event_last(const std::string& prefix);
// An agent host's own events (escape, camera off): <p>/event/agent/<robot_id>.
std::string key_event_agent(const std::string& prefix, std::uint16_t robot_id);
std::string key_event_agent(const std::string& prefix, const std::string& robot_id);
std::string key_tracking(const std::string& prefix, std::uint16_t robot_id);
// The state server's acknowledgement of a robot's observations: <p>/ack/obs/<robot_id>.
std::string key_obs_ack(const std::string& prefix, std::uint16_t robot_id);

}  // namespace mas::bus
