// The agent host's control loop: each step polls the robot, runs the hybrid controller on the
// newest pose, peers and map, fills the rest of the step with image strips, and publishes what
// protocol/bus.md asks of an agent. Time is mission time (MissionClock), the link is wall time.
#include "agent.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

#include <unistd.h>

#include <opencv2/core.hpp>

#include "ir_calibration.hpp"
#include "upright.hpp"

namespace agent_host::app {

namespace bus = mas::bus;
namespace zb = agent::bus;
using lk::Clock;

namespace {

constexpr double kCmPerStep = 3.14159265358979323846 * 4.1 / 1000.0;  // frames.md: 4.1 cm wheels
// Mission seconds without a map from the state server (it publishes 10 per second) after which
// it is taken for gone (dead, restarting): the robot is held until maps come again.
constexpr double kServerSilenceS = 3.0;

lk::LinkOptions link_options(const AgentConfig& c) {
  lk::LinkOptions o;
  o.client.device = c.device;
  o.client.reply_timeout = std::chrono::milliseconds(c.reply_timeout_ms);
  o.client.camera = c.camera;
  o.client.camera_config.mode = c.camera_grey ? 0 : 1;
  o.client.camera_config.width = static_cast<uint16_t>(c.camera_width);
  o.client.camera_config.height = static_cast<uint16_t>(c.camera_height);
  o.client.camera_config.zoom = static_cast<uint16_t>(c.camera_zoom);
  o.client.strip_rows = static_cast<unsigned>(c.strip_rows);
  o.client.watchdog_ms = static_cast<uint16_t>(c.watchdog_ms);
  o.client.speed_lease = c.speed_lease;
  o.client.stream_rate_hz = static_cast<unsigned>(c.stream_rate_hz);
  o.client.stream_budget_bps = c.stream_budget_bps;
  o.client.stream_start_budget_bps = c.stream_start_budget_bps;
  o.client.time_scale = c.time_scale;
  o.backoff_min = std::chrono::milliseconds(c.backoff_min_ms);
  o.backoff_max = std::chrono::milliseconds(c.backoff_max_ms);
  o.failures_to_reconnect = static_cast<unsigned>(c.failures_to_reconnect);
  // The gap bound is mission time; the link schedules in wall time.
  o.max_prox_gap = std::chrono::microseconds(static_cast<int64_t>(c.max_prox_gap_ms * 1000.0 / c.time_scale));
  o.margin = std::chrono::microseconds(static_cast<int64_t>(std::max(1000.0, 5000.0 / c.time_scale)));
  o.stale_after = std::chrono::microseconds(static_cast<int64_t>(100000.0 / c.time_scale));
  return o;
}

const char* mode_name(control::Mode m) {
  switch (m) {
    case control::Mode::kPlanner: return "planner";
    case control::Mode::kAvoid: return "avoid";
    case control::Mode::kSafetyStop: return "stop";
    case control::Mode::kDone: return "done";
    case control::Mode::kEscape: return "escape";
    default: return "idle";
  }
}

cv::Mat to_mat(const mas::serial::Image& img) {
  if (img.mode == 0) return cv::Mat(img.height, img.width, CV_8UC1, const_cast<uint8_t*>(img.pixels.data())).clone();
  cv::Mat m(img.height, img.width, CV_8UC3);
  for (unsigned y = 0; y < img.height; ++y)
    for (unsigned x = 0; x < img.width; ++x) {
      const auto c = img.rgb(x, y);
      m.at<cv::Vec3b>(static_cast<int>(y), static_cast<int>(x)) = cv::Vec3b(c.r, c.g, c.b);  // RGB order
    }
  return m;
}

}  // namespace

int16_t Agent::wheel(int speed, int side) const {  // wheel.factors, within the firmware's range
  return static_cast<int16_t>(std::clamp<long>(std::lround(speed * cfg_.wheel_factors[static_cast<std::size_t>(side)]), -1000, 1000));
}

Agent::Agent(AgentConfig cfg)
    : cfg_(std::move(cfg)),
      clock_(cfg_.time_scale, cfg_.time_origin),
      inbox_(static_cast<uint16_t>(cfg_.robot_id), cfg_.bus_prefix, rejects_),
      controller_(cfg_.controller),
      link_(link_options(cfg_)) {}

Agent::~Agent() = default;

bool Agent::start(const std::atomic<bool>& stop) {
  process_start_ = clock_.now();
  const auto patience = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(cfg_.connect_timeout_s));
  log_info("settings other than the defaults: " + changed_settings(cfg_));
  const double give_up_at = clock_.now() + cfg_.device_wait_s;
  for (;;) {
    if (cfg_.device_wait_s > 0 && !device_exists() && !wait_for_device(stop, give_up_at)) return false;
    const bool calibrated = calibrate_at_start(patience, stop);
    if (calibrated && link_.start(patience, [&stop] { return stop.load(); })) break;
    // The device went again while it was being set up (a pty hung up once more): wait again.
    if (!device_exists() && !stop.load() && clock_.now() < give_up_at) continue;
    if (calibrated) log_error("cannot use the robot on " + cfg_.device + ": " + link_.last_error());
    else if (!device_exists() && !stop.load() && cfg_.device_wait_s > 0)
      log_error("giving up: device " + cfg_.device + " went away during start-up and was not back within " +
                "link.device_wait_s of mission time");
    return false;
  }
  const auto& fw = link_.firmware();
  log_info(std::string("robot firmware: ") + mas::serial::to_string(fw.kind) + " '" + fw.version + "'" +
           (fw.has_watchdog() ? ", command watchdog " + std::to_string(cfg_.watchdog_ms) + " ms" : ", no watchdog (stock)") +
           (link_.streaming() ? ", streaming " + std::to_string(link_.client().stream_info().rate) + " Hz"
                              : ", polling"));
  warn_camera_off();
  if (!session_ && !open_bus(true)) {
    link_.shutdown();
    return false;
  }
  fetch_late_joiner_state();
  publish_camera_off();   // a reason found while connecting the link
  std::ostringstream bus_desc;
  if (!cfg_.zenoh_config.empty()) bus_desc << "config " << cfg_.zenoh_config;
  for (const auto& e : cfg_.connect) bus_desc << " connect " << e;
  std::ostringstream ready;
  ready << "agent_host " << cfg_.robot_id << " ready: device " << cfg_.device << ", bus" << bus_desc.str()
        << ", prefix '" << cfg_.bus_prefix << "', " << cfg_.rate_hz << " Hz, time scale " << cfg_.time_scale
        << (cfg_.camera ? ", camera on" : ", camera off");
  log_info(ready.str());
  return true;
}

bool Agent::open_bus(bool fatal) {
  try {
    zb::SessionOptions so;
    so.config_file = cfg_.zenoh_config;
    if (cfg_.zenoh_config.empty()) so.mode = cfg_.zenoh_mode;
    so.connect = cfg_.connect;
    so.listen = cfg_.listen;
    so.multicast_scouting = zb::Scouting::Off;
    session_ = std::make_unique<zb::Session>(so);
    const std::string& p = cfg_.bus_prefix;
    const auto id = static_cast<uint16_t>(cfg_.robot_id);
    pose_sub_ = session_->declare_subscriber(bus::key_pose(p, std::string("*")), [this](const zb::Sample& s) {
      inbox_.on_pose(s.key, s.payload.data, s.payload.size, clock_.now());
    });
    map_sub_ = session_->declare_subscriber(bus::key_map(p), [this](const zb::Sample& s) {
      inbox_.on_map(s.payload.data, s.payload.size, clock_.now());
    });
    event_sub_ = session_->declare_subscriber(bus::key_event(p), [this](const zb::Sample& s) {
      inbox_.on_event(s.payload.data, s.payload.size);
    });
    obs_pub_ = session_->declare_publisher(bus::key_obs(p, id), zb::qos::observation());
    ack_sub_ = session_->declare_subscriber(bus::key_obs_ack(p, id), [this](const zb::Sample& s) {
      outbox_.on_ack(s.payload.data, s.payload.size, rejects_);
    });
    telemetry_pub_ = session_->declare_publisher(bus::key_telemetry(p, id), zb::qos::telemetry());
    heartbeat_pub_ = session_->declare_publisher(bus::key_heartbeat(p, "agent", id), zb::qos::heartbeat());
    event_pub_ = session_->declare_publisher(bus::key_event_agent(p, id), zb::qos::event());  // escapes, camera off
    clock_sync_ = std::make_unique<ClockSync>(*session_, clock_, p, id, rejects_);  // pose ages across hosts
    return true;
  } catch (const std::exception& e) {
    clock_sync_.reset();
    pose_sub_ = {};
    map_sub_ = {};
    event_sub_ = {};
    ack_sub_ = {};
    obs_pub_ = {};
    telemetry_pub_ = {};
    heartbeat_pub_ = {};
    event_pub_ = {};
    session_.reset();
    if (fatal) log_error("cannot open the Zenoh session: " + std::string(e.what()));
    else if (!bus_warned_) log_warn("cannot open the Zenoh session (trying again): " + std::string(e.what()));
    bus_warned_ = true;
    return false;
  }
}

bool Agent::device_exists() const { return ::access(cfg_.device.c_str(), F_OK) == 0; }

bool Agent::wait_for_device(const std::atomic<bool>& stop, double give_up_at) {
  const double t0 = clock_.now();
  // "waiting for its device" is also the tool's sign that this host is up (components.py).
  std::ostringstream say;
  say << "agent_host " << cfg_.robot_id << " waiting for its device " << cfg_.device
      << ": it does not exist (a hung-up pty, an rfcomm bind not made yet); looking again with back-off for up to "
      << cfg_.device_wait_s << " s of mission time (link.device_wait_s)";
  log_warn(say.str());
  auto backoff = std::chrono::milliseconds(cfg_.backoff_min_ms);
  auto look_at = Clock::now();
  double report_at = t0;
  control::ControllerOutputs absent;  // what telemetry says meanwhile: stopped, link down
  absent.mode = control::Mode::kSafetyStop;
  absent.stop_reason = control::kStopLinkDown;
  while (!stop.load()) {
    const double now = clock_.now();
    if (now >= report_at) {  // 1 Hz of mission time: alive, its robot absent
      if (!session_) open_bus(false);
      if (session_) {
        publish_heartbeat(now, bus::STATE_STARTING);
        publish_telemetry(now, absent, lk::LinkState::Down, std::nullopt);
      }
      report_at = now + 1.0;
    }
    if (Clock::now() >= look_at) {
      if (device_exists()) {
        log_info("device " + cfg_.device + " is there after " + std::to_string(static_cast<int>(now - t0)) +
                 " s of mission time: connecting");
        return true;
      }
      look_at = Clock::now() + backoff;
      backoff = std::min(backoff * 2, std::chrono::milliseconds(cfg_.backoff_max_ms));
    }
    if (now >= give_up_at) {
      std::ostringstream e;
      e << "giving up: device " << cfg_.device << " did not appear within " << cfg_.device_wait_s
        << " s of mission time (link.device_wait_s)";
      log_error(e.str());
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  log_info("stopping: still waiting for the device");
  if (session_) publish_heartbeat(clock_.now(), bus::STATE_STOPPING);
  return false;
}

bool Agent::calibrate_at_start(Clock::duration patience, const std::atomic<bool>& stop) {
  const IrCalibration cal = calibrate_ir(cfg_, patience, stop);
  if (cfg_.ir_calibrate && !cal.reached) {
    if (device_exists() || stop.load() || cfg_.device_wait_s <= 0)
      log_error("cannot use the robot on " + cfg_.device + " (IR calibration): " + cal.error);
    else
      log_warn("IR calibration: " + cfg_.device + " went away: " + cal.error);  // waited for again
    return false;
  }
  const std::string record = calibration_json(cfg_, cal);  // with the configured offsets
  cfg_.ir_offsets = cal.offsets;
  std::string offs;
  for (int o : cal.offsets) offs += (offs.empty() ? "" : ",") + std::to_string(o);
  if (cal.ran) log_info("IR calibration: K done in open space, offsets " + offs);
  else if (!cal.error.empty()) log_warn("IR calibration: " + cal.error + "; offsets " + offs);
  for (const auto& w : cal.warnings) log_warn("IR calibration: " + w);
  if (!cfg_.ir_calibration_file.empty()) {
    const std::string tmp = cfg_.ir_calibration_file + ".tmp";
    std::ofstream f(tmp);
    f << record;
    f.close();
    if (!f || std::rename(tmp.c_str(), cfg_.ir_calibration_file.c_str()) != 0)
      log_warn("IR calibration: cannot write " + cfg_.ir_calibration_file);
  }
  return true;
}

void Agent::fetch_late_joiner_state() {
  const std::string& p = cfg_.bus_prefix;
  bus::MapRequest req;
  req.robot_id = static_cast<uint16_t>(cfg_.robot_id);
  req.planes = bus::PLANE_VISITS;
  const auto payload = bus::encode(req);
  try {
    const int n = session_->get(bus::key_map_current(p), [this](std::string_view, zb::Bytes b, bool is_error) {
      if (is_error) return log_warn("map/current replied with an error");
      inbox_.on_map(b.data, b.size, clock_.now());
    }, std::chrono::milliseconds(1500), zb::Bytes(payload));
    if (n == 0) log_info("no map yet (no reply on " + bus::key_map_current(p) + "): waiting for " + bus::key_map(p));
    session_->get(bus::key_event_last(p), [this](std::string_view, zb::Bytes b, bool is_error) {
      if (!is_error) inbox_.on_event(b.data, b.size);
    }, std::chrono::milliseconds(1000));
  } catch (const std::exception& e) {
    log_warn(std::string("late-joiner queries failed: ") + e.what());
  }
}

void Agent::track_path(const bus::Pose& p) {
  if (!p.tracking_valid) return;
  if (totals_.last_pose && totals_.last_pose->seq == p.seq) return;
  if (totals_.last_pose) {
    const double d = std::hypot(p.x - totals_.last_pose->x, p.z - totals_.last_pose->z);
    if (d < 20.0) totals_.path_length_cm += d;  // a bigger jump is a tracking glitch, not motion
  }
  totals_.last_pose = p;
}

void Agent::step(double now, Clock::time_point next_wall) {
  InboxSnapshot snap = inbox_.snapshot(now, cfg_.peer_timeout_s);
  if (snap.run.starts != last_run_starts_) {  // a new run: forget the finished one
    last_run_starts_ = snap.run.starts;
    controller_.reset();
  }
  if (snap.maps != maps_seen_ || last_map_at_ < 0) {  // (the first step starts the grace period)
    maps_seen_ = snap.maps;
    last_map_at_ = now;
  }
  if ((now - last_map_at_ > kServerSilenceS) != holding_) {
    holding_ = !holding_;
    if (holding_) log_warn("no map from the state server for " + std::to_string(static_cast<int>(kServerSilenceS)) +
                           " s of mission time: holding the robot until it is back");
    else log_info("maps from the state server again: resuming");
  }
  control::ControllerInputs in;
  std::optional<bus::Pose> own;
  if (snap.own) {
    own = snap.own->pose;
    in.pose = {own->x, own->z, own->heading};
    in.pose_valid = own->tracking_valid;
    in.pose_age_s = clock_sync_->pose_age(now, own->stamp);  // stamped on the bridge's machine
    pose_age_ = in.pose_age_s;
    track_path(*own);
  } else {
    in.pose_valid = false;
    in.pose_age_s = 1e9;
    pose_age_ = -1;
  }
  // The last step's speeds go out with this poll: only if the pose is still fresh now (they
  // were decided on its age then; a late step must not carry them on a stale pose).
  if (!in.pose_valid || !(in.pose_age_s <= cfg_.controller.max_pose_age_s)) {
    // (What the robot drove on is what the link last wrote, not this loop's unsent command_:
    // after a zero command it stood; after a stop it drove until the stop.)
    const auto& cl = link_.client();
    if ((command_.left != 0 || command_.right != 0) && own && (cl.driving() || cl.motors_stopped())) {
      // The link may have stopped the motors at the pose's deadline already (in one of its
      // waits): the robot drove until then, not until now.
      // Or the robot stopped itself when the lease its last speeds carried ran out (our firmware,
      // streaming): at the lease's end plus the command's transit (the link's shortest round
      // trip, an estimate).
      double age = clock_sync_->pose_age(now, own->stamp);
      const auto wall = lk::Clock::now();
      auto stopped = wall;
      if (cl.motors_stopped() && cl.last_stop() <= wall) stopped = cl.last_stop();
      else if (const auto lease = cl.lease_end()) stopped = std::min(wall, *lease + cl.shortest_round_trip());
      age -= std::chrono::duration<double>(wall - stopped).count() * cfg_.time_scale;
      note_stale_drive(std::max(0.0, age));
    }
    command_ = {};
  }
  // The link's waits (a reply that times out on a noisy line) stop the robot when the pose turns
  // stale, not only this loop between them.
  bound_drive();
  lk::StepResult r = link_.poll_step(command_);
  if (r.sample) {
    for (std::size_t i = 0; i < control::kNumIr; ++i)  // the host's calibration (ir.offsets)
      in.ir[i] = static_cast<int16_t>(std::max(0, r.sample->prox[i] - cfg_.ir_offsets[i]));
    if (!have_steps0_) {
      steps_left0_ = r.sample->steps_left;
      steps_right0_ = r.sample->steps_right;
      have_steps0_ = true;
    }
    last_sample_ = r.sample;
    prox_age_.add(std::chrono::duration<double, std::milli>(Clock::now() - r.sample->time).count() * cfg_.time_scale);
    robot_age_.add(std::chrono::duration<double, std::milli>(Clock::now() - r.sample->sampled).count() * cfg_.time_scale);
  }
  in.link = r.sample ? control::LinkState::kUp
                     : r.state == lk::LinkState::Reconnecting ? control::LinkState::kReconnecting : control::LinkState::kDown;
  for (const auto& tp : snap.peers)
    in.peers.push_back(control::Peer{tp.pose.robot_id, {tp.pose.x, tp.pose.z, tp.pose.heading}, cfg_.peer_charge});
  control::MapView view;
  if (snap.new_map) {
    const bus::MapMsg& m = *snap.new_map;
    view.rows = m.rows;
    view.cols = m.cols;
    view.cell_size = m.cell_size;
    view.origin_x = m.origin_x;
    view.origin_z = m.origin_z;
    view.occupancy = m.occupancy.data();
    view.visits = m.visits ? m.visits->data() : nullptr;
    view.coverage_count = m.coverage_count;
    view.revision = m.seq;
    in.map = &view;
    last_explored_ = m.explored_fraction;
  }
  control::DetectionResult detections;
  if (pending_image_) {
    // Upright first: the robot reports how its sensor is mounted (streaming info packet) unless
    // camera.orientation says so for it.
    const int mount = cfg_.camera_orientation >= 0 ? cfg_.camera_orientation : link_.client().stream_info().orientation;
    detections = control::detect_targets(upright(to_mat(*pending_image_), static_cast<uint8_t>(mount)), cfg_.detector);
    if (!detections.error.empty()) rejects_.reject("bad_image", detections.error);
    else in.detections = &detections.targets;
    pending_image_.reset();
  }
  in.run_complete = snap.run.stop();
  in.time_s = now;
  control::ControllerOutputs out = controller_.step(in);
  if (out.escape_event) publish_escape(now, *out.escape_event);
  if (out.mode == control::Mode::kPlanner) {
    ++totals_.planner_steps;
    totals_.geodesic_steps += out.plan.geodesic ? 1u : 0u;
  }
  if (!out.map_error.empty()) rejects_.reject("bad_value", "map refused: " + out.map_error);
  command_ = r.sample ? lk::WheelSpeeds{wheel(out.speeds.left, 0), wheel(out.speeds.right, 1)} : lk::WheelSpeeds{};
  if (holding_) command_ = {};  // the state server is away: nothing we see would be mapped

  const bool image_due = cfg_.camera && (cfg_.camera_rate_hz <= 0 || now >= next_image_);
  fill_rest(next_wall, image_due, r);
  if (link_.counters().heals != logged_heals_) {  // the link found a garbage or silent stream and set it up again
    logged_heals_ = link_.counters().heals;
    log_warn("link: " + link_.client().heal_reason() + "; camera, watchdog and stream set up again (" +
             std::to_string(link_.counters().garbage_streams) + " garbage streams so far)");
  }
  if (link_.images_blocked() && !warned_images_) {
    warned_images_ = true;
    const double rtt_ms = std::chrono::duration<double, std::milli>(link_.client().predicted_poll()).count() * cfg_.time_scale;
    log_warn("camera off: image strips cannot fit between polls within link.max_prox_gap_ms = " +
             std::to_string(cfg_.max_prox_gap_ms) + " ms on this link (poll round trip " +
             std::to_string(static_cast<int>(rtt_ms + 0.5)) + " ms of mission time; " +
             link_.polling_reason() + "); raise link.max_prox_gap_ms"
             " (e.g. 250) to get images at the cost of older proximity");
    warned_camera_ = link_.camera_off_reason();
    camera_off_unsent_ = true;
    publish_camera_off();
  }
  if (link_.images_resumed() != logged_resumed_) {  // the round trip got shorter: strips fit again
    logged_resumed_ = link_.images_resumed();
    warned_images_ = false;
    warned_camera_.clear();
    const double rtt_ms = std::chrono::duration<double, std::milli>(link_.client().predicted_poll()).count() * cfg_.time_scale;
    log_info("camera back on: the poll round trip is " + std::to_string(static_cast<int>(rtt_ms + 0.5)) +
             " ms of mission time, image strips fit between polls again");
  }
  if (link_.client().budget_changes() != logged_budget_) {
    logged_budget_ = link_.client().budget_changes();
    log_info("link: " + link_.client().budget_reason());
  }
  if (!link_.images_blocked()) warn_camera_off();
  if (r.image) {
    pending_image_ = std::move(r.image);
    ++totals_.images;
    if (cfg_.camera_rate_hz > 0) next_image_ = now + 1.0 / cfg_.camera_rate_hz;
  }

  if (!out.observations.empty()) {
    bus::Observation o;
    o.robot_id = static_cast<uint16_t>(cfg_.robot_id);
    o.seq = obs_seq_++;
    o.stamp = clock_sync_->to_server(now);  // every stamp we publish is on the server's clock
    for (const auto& ob : out.observations) {
      if (o.entries.size() == bus::kMaxObsEntries) break;
      o.entries.push_back(bus::ObsEntry{ob.sensor, ob.index, static_cast<float>(ob.x), static_cast<float>(ob.z)});
      if (ob.sensor == bus::SENSOR_PROX) ++totals_.prox_detections;
      if (ob.sensor == bus::SENSOR_CAMERA) ++totals_.image_detections;
    }
    try {
      std::vector<uint8_t> bytes = bus::encode(o);
      if (obs_pub_.put(zb::Bytes(bytes)) != 0) ++bus_errors_;
      outbox_.sent(o.seq, std::move(bytes), now);  // until the state server acknowledges it
    } catch (const std::exception& e) {  // a non-finite cell from a bad input must not kill us
      rejects_.reject("bad_value", std::string("observation not sent: ") + e.what());
    }
  }
  for (auto& bytes : outbox_.due(now))  // unacknowledged: the server may have been down
    if (obs_pub_.put(zb::Bytes(bytes)) != 0) ++bus_errors_;
  ++totals_.steps;
  last_out_ = out;
  last_link_ = r.state;
  last_snap_ = snap;
  publish_telemetry(now, out, r.state, own);
}

Clock::time_point Agent::drive_deadline() {
  if (command_.left == 0 && command_.right == 0) return Clock::time_point::max();
  const auto own = inbox_.own_pose();
  if (!own || !own->pose.tracking_valid) return Clock::time_point::min();
  const auto wall = Clock::now();
  const double age = std::max(0.0, clock_.now() + clock_sync_->offset() - own->pose.stamp);  // as pose_age(), uncounted
  const double left = cfg_.controller.max_pose_age_s - age;
  if (!(left > 0)) return Clock::time_point::min();
  return wall + clock_.to_wall(left);
}

void Agent::bound_drive() {
  const auto d = drive_deadline();
  link_.set_drive_deadline(d == Clock::time_point::max() ? std::nullopt : std::optional<Clock::time_point>(d));
}

void Agent::fill_rest(Clock::time_point next_wall, bool image_due, lk::StepResult& r) {
  for (;;) {
    if (drive_deadline() <= Clock::now()) break;
    const auto until = std::min(next_wall, drive_deadline());
    bound_drive();
    link_.fill_step(command_, until, image_due && !r.image, r);  // (at most one image a step)
    if (until >= next_wall || link_.state() != lk::LinkState::Up) return;
    // fill_step may return early (no camera, nothing fits): wait for the deadline, awake to a
    // newer pose (which moves it) and to a stop.
    while (Clock::now() < until && !(stop_ && stop_->load()) && drive_deadline() <= until)
      std::this_thread::sleep_for(std::min<Clock::duration>(until - Clock::now(), std::chrono::milliseconds(5)));
    if (stop_ && stop_->load()) return;
  }
  // The newest pose turned stale before the step's end: zero speeds now, not with the next step.
  if (const auto own = inbox_.own_pose(); own && (command_.left != 0 || command_.right != 0))
    note_stale_drive(std::max(0.0, clock_.now() + clock_sync_->offset() - own->pose.stamp));
  command_ = {};
  ++pose_stops_;
  if (link_.state() != lk::LinkState::Up) return;
  bound_drive();
  lk::StepResult z = link_.poll_step(command_);
  if (z.sample) last_sample_ = z.sample;
  if (z.image && !r.image) r.image = std::move(z.image);
  if (Clock::now() < next_wall) link_.fill_step(command_, next_wall, image_due && !r.image, r);
}

void Agent::warn_camera_off() {
  const std::string why = link_.camera_off_reason();
  if (why.empty() || why == warned_camera_) return;
  warned_camera_ = why;
  log_warn("camera off: " + why);
  camera_off_unsent_ = true;
  publish_camera_off();
}

void Agent::publish_camera_off() {
  // Once per distinct reason, on the bus as soon as there is a session (protocol/bus.md event 6).
  if (!camera_off_unsent_ || !session_) return;
  camera_off_unsent_ = false;
  bus::Event ev;
  ev.robot_id = static_cast<uint16_t>(cfg_.robot_id);
  ev.seq = camera_off_seq_++;
  const double now = clock_.now();
  ev.stamp = clock_sync_ ? clock_sync_->to_server(now) : now;
  ev.mission_time = std::max(0.0, now - start_mission_);
  ev.explored_fraction = std::clamp(last_explored_, 0.0f, 1.0f);
  ev.event = bus::EVENT_CAMERA_OFF;
  const std::string reason = "camera off: " + warned_camera_;
  ev.reason = reason.substr(0, bus::kMaxReasonBytes);  // ASCII: no code point is cut
  try {
    if (event_pub_.put(zb::Bytes(bus::encode(ev))) != 0) ++bus_errors_;
  } catch (const std::exception& ex) {
    rejects_.reject("bad_value", std::string("camera-off event not sent: ") + ex.what());
  }
}

void Agent::publish_telemetry(double now, const control::ControllerOutputs& out, lk::LinkState ls,
                              const std::optional<bus::Pose>& own) {
  bus::Telemetry t;
  t.robot_id = static_cast<uint16_t>(cfg_.robot_id);
  t.seq = telemetry_seq_++;
  t.stamp = clock_sync_->to_server(now);
  if (last_sample_ && have_steps0_) {
    t.dist_left = static_cast<float>((last_sample_->steps_left - steps_left0_) * kCmPerStep);
    t.dist_right = static_cast<float>((last_sample_->steps_right - steps_right0_) * kCmPerStep);
  }
  t.heading_cmd = static_cast<float>(out.heading_cmd);
  t.heading = own ? own->heading : 0.0f;
  t.speed_left = command_.left;
  t.speed_right = command_.right;
  t.mode = static_cast<uint8_t>(out.mode);
  t.link = static_cast<uint8_t>(ls);
  t.stop_reason = out.stop_reason;
  t.steps = totals_.steps;
  t.prox_detections = totals_.prox_detections;
  t.image_detections = totals_.image_detections;
  t.images = totals_.images;
  t.link_errors = static_cast<uint32_t>(link_.counters().errors());
  t.path_length = static_cast<float>(totals_.path_length_cm);
  try {
    if (telemetry_pub_.put(zb::Bytes(bus::encode(t))) != 0) ++bus_errors_;
  } catch (const std::exception& e) {  // a non-finite heading from a bad pose must not kill us
    rejects_.reject("bad_value", std::string("telemetry not sent: ") + e.what());
  }
}

void Agent::publish_escape(double now, const control::EscapeEvent& e) {
  log_info(e.reason);
  if (!e.start) return;  // the bus carries the starts; the log has both
  bus::Event ev;
  ev.robot_id = static_cast<uint16_t>(cfg_.robot_id);
  ev.seq = escape_seq_++;
  ev.stamp = clock_sync_->to_server(now);
  ev.mission_time = std::max(0.0, now - start_mission_);
  ev.explored_fraction = std::clamp(last_explored_, 0.0f, 1.0f);
  ev.event = bus::EVENT_ESCAPE;
  ev.reason = e.reason.substr(0, bus::kMaxReasonBytes);  // ASCII: no code point is cut
  try {
    if (event_pub_.put(zb::Bytes(bus::encode(ev))) != 0) ++bus_errors_;
  } catch (const std::exception& ex) {
    rejects_.reject("bad_value", std::string("escape event not sent: ") + ex.what());
  }
}

void Agent::publish_heartbeat(double now, uint8_t state) {
  bus::Heartbeat h;
  h.robot_id = static_cast<uint16_t>(cfg_.robot_id);
  h.seq = heartbeat_seq_++;
  h.stamp = clock_sync_->to_server(now);
  h.role = bus::ROLE_AGENT;
  h.state = state;
  h.uptime_ms = static_cast<uint32_t>(std::max(0.0, (now - process_start_) * 1000.0));
  if (heartbeat_pub_.put(zb::Bytes(bus::encode(h))) != 0) ++bus_errors_;
}

void Agent::log_status(double now) {
  const auto& c = link_.counters();
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << "status t=" << (now - start_mission_) << "s mode " << mode_name(last_out_.mode) << " speeds "
    << command_.left << "/" << command_.right << " pose age ";
  if (pose_age_ < 0) s << "none"; else s << pose_age_ << "s";
  s << " link " << lk::to_string(last_link_) << " polls " << c.polls << " errors " << c.errors() << " (timeouts "
    << c.timeouts << " garbage " << c.garbage << " hangups " << c.hangups << " reconnects " << c.reconnects
    << " garbage streams " << c.garbage_streams << " heals " << c.heals << " stale stops " << c.stale_stops
    << ") pose stale stops " << pose_stops_;
  if (stale_drive_max_s_ >= 0) s << " (oldest pose driven on " << std::setprecision(3) << stale_drive_max_s_ << std::setprecision(2) << "s)";
  s << " images " << totals_.images << " prox hits " << totals_.prox_detections << " targets "
    << totals_.image_detections << " peers " << last_snap_.peers.size() << " maps " << last_snap_.maps
    << " escapes " << controller_.escapes() << " rejects " << rejects_.total() << " planner steps "
    << totals_.planner_steps << " on the geodesic field " << totals_.geodesic_steps;
  s << " frames received " << c.images;  // by the link; "images" counts those the steps used
  if (prox_age_.count())
    s << " prox age ms median " << prox_age_.quantile(0.5) << " p99 " << prox_age_.quantile(0.99)
      << " from the robot's sample median " << robot_age_.quantile(0.5) << " p99 " << robot_age_.quantile(0.99)
      << " max " << robot_age_.quantile(1.0);
  s << " clock offset " << clock_sync_->describe(now);
  if (bus_errors_) s << " bus put errors " << bus_errors_;
  if (late_steps_) s << " late steps " << late_steps_ << " (worst " << worst_late_s_ << " s)";
  const ObsOutbox::Counts ob = outbox_.counts();
  s << " obs unacked " << ob.pending << " resent " << ob.resent << " given up " << ob.dropped;
  if (last_out_.stop_reason) s << " stop_reason " << last_out_.stop_reason;
  log_info(s.str());
}

int Agent::run(const std::atomic<bool>& stop) {
  stop_ = &stop;
  start_mission_ = clock_.now();
  next_heartbeat_ = start_mission_;
  next_image_ = start_mission_;
  const auto period = clock_.to_wall(1.0 / cfg_.rate_hz);
  const auto status_period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(cfg_.status_period_s));
  auto next = Clock::now();
  next_status_ = next + status_period;
  while (!stop.load()) {
    next += period;
    if (const auto late = Clock::now() - next; late > Clock::duration::zero()) {  // fell behind: skip, never burst
      // (a step that ran late: the robot held its speeds that long; see the pose age bound)
      ++late_steps_;
      worst_late_s_ = std::max(worst_late_s_, std::chrono::duration<double>(late).count() * cfg_.time_scale);
      next = Clock::now() + period;
    }
    const double now = clock_.now();
    step(now, next);
    if (now >= next_heartbeat_) {
      const bool healthy = last_link_ == lk::LinkState::Up && pose_age_ >= 0 &&
                           pose_age_ <= cfg_.controller.max_pose_age_s &&
                           clock_sync_->status(now) == OffsetStatus::Ok &&  // unknown or drifting: degraded
                           !holding_;
      publish_heartbeat(now, healthy ? bus::STATE_RUNNING : bus::STATE_DEGRADED);
      next_heartbeat_ += 1.0;  // 1 Hz of mission time
      if (next_heartbeat_ < now) next_heartbeat_ = now + 1.0;
    }
    if (Clock::now() >= next_status_) {
      log_status(now);
      next_status_ += status_period;
    }
    while (!stop.load() && Clock::now() < next)  // stay responsive to a signal
      std::this_thread::sleep_for(std::min<Clock::duration>(next - Clock::now(), std::chrono::milliseconds(20)));
  }
  log_info("stopping: sending zero speeds");
  publish_heartbeat(clock_.now(), bus::STATE_STOPPING);
  const bool stopped = link_.shutdown();
  log_status(clock_.now());
  if (!stopped) {
    log_error("the robot did not confirm the stop: " + link_.last_error());
    return kExitRuntime;
  }
  log_info("robot stopped; exiting");
  return kExitOk;
}

}  // namespace agent_host::app
