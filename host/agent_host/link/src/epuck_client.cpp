// e-puck client: the request/reply sequences of protocol/serial.md over a SerialPort, with
// garbage detection (stray or surplus bytes, implausible values) and resynchronisation.
#include "agent_host/link/epuck_client.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace agent::link {

namespace ser = mas::serial;
using std::chrono::duration_cast;
using std::chrono::microseconds;
using std::chrono::milliseconds;

namespace {

// The watchdog a stop sets while speeds carry leases: the lease ends with the stop (if the
// zero speeds are lost, the robot stops itself 1 ms later; a later command restarts only that).
constexpr uint16_t kLeaseEndMs = 1;

Clock::duration wire_time(std::size_t bytes) {
  return microseconds(static_cast<int64_t>(bytes * ser::kSecondsPerByte * 1e6));
}


int16_t clamp_speed(int16_t v) {
  return static_cast<int16_t>(std::clamp<int>(v, -ser::kMaxSpeed, ser::kMaxSpeed));
}

}  // namespace

namespace {

uint8_t budget_units(double bps) {  // 0: the wire
  namespace st = ser::stream;
  if (bps >= 11520.0) return 0;
  return static_cast<uint8_t>(std::clamp<double>(std::floor(bps / st::kBudgetUnit), st::kBudgetMin, st::kBudgetMax));
}

}  // namespace

EpuckClient::EpuckClient(ClientOptions opt) : opt_(std::move(opt)) {
  if (opt_.stream_budget_bps > 0) {  // given: kept as it is (the wire at 11520 and above)
    budget_auto_ = false;
    budget_ = budget_units(opt_.stream_budget_bps);
  } else if (opt_.stream_start_budget_bps > 0) {
    budget_ = budget_units(opt_.stream_start_budget_bps);
    ramping_ = budget_ != 0;
  }
}

void EpuckClient::Estimate::add(Clock::duration sample) {
  if (mean == Clock::duration::zero()) {
    mean = sample;
    dev = sample / 4;
    return;
  }
  const auto err = sample > mean ? sample - mean : mean - sample;
  dev = dev - dev / 4 + err / 4;
  mean = mean - mean / 8 + sample / 8;
}

bool EpuckClient::connect() {
  if (!port_.open(opt_.device)) {
    error_ = port_.last_error();
    return false;
  }
  resync();
  if (!identify()) {
    port_.close();
    return false;
  }
  left_.rebase();
  right_.rebase();
  frame_mismatch_heals_ = 0;
  if (!setup()) {
    port_.close();
    return false;
  }
  if (connected_once_) ++counters_.reconnects;
  connected_once_ = true;
  return true;
}

bool EpuckClient::setup() {
  heal_due_.clear();
  if (fw_.has_watchdog() && opt_.watchdog_ms > 0) {
    std::string reply;
    if (!ascii(ser::watchdog_command(opt_.watchdog_ms), &reply)) {
      error_ = "firmware did not accept the watchdog command: " + error_;
      return false;
    }
  }
  if (opt_.camera && !configure_camera()) return false;
  camera_off_.clear();
  if (fw_.has_streaming() && opt_.stream_rate_hz > 0 && !start_stream()) return false;
  rearm_watchdog_ = recheck_window_ = false;
  reassert_at_ = Clock::now() + opt_.reassert_period;
  bad_run_ = 0;
  return true;
}

bool EpuckClient::reestablish(const std::string& why) {
  if (!port_.is_open()) return false;
  ++counters_.heals;
  heal_reason_ = why;
  heal_due_.clear();
  if (streaming_) {  // stop it first: the drain in resync then ends as soon as the stream does
    ser::Bytes stop;
    if (lease_mode()) stop = ser::encode(ser::BinRequest().set_watchdog(kLeaseEndMs));  // (as write_stop)
    const auto s = ser::stream::stop_command();
    stop.insert(stop.end(), s.begin(), s.end());
    const Io w = port_.write_all(stop, Clock::now() + opt_.reply_timeout);
    if (w != Io::Ok) {
      on_hangup(w);
      return false;
    }
  }
  streaming_ = false;
  rx_.clear();
  resync();
  if (!port_.is_open()) return false;
  if (!setup()) {
    error_ = "could not set the robot up again (" + why + "): " + error_;
    port_.close();
    return false;
  }
  return true;
}

bool EpuckClient::write_stop() {
  // The zeros end a batch that lost bytes (and fill a pending argument), '\r' ends a line, so
  // the -'D' 0 0 that follows is parsed as a command whatever state the parser was left in.
  // With leases, -'x' 1 ends the lease too: if the -'D' is lost, the robot stops 1 ms later,
  // and a later command does not restart the old lease's count.
  ser::Bytes seq{0, 0, 0, 0, 0, '\r'};
  ser::BinRequest stop;
  if (lease_mode()) stop.set_watchdog(kLeaseEndMs);
  const ser::Bytes cmd = ser::encode(stop.set_speeds(0, 0));
  seq.insert(seq.end(), cmd.begin(), cmd.end());
  const Io w = port_.write_all(seq, Clock::now() + opt_.reply_timeout);
  if (w != Io::Ok) {
    on_hangup(w);
    return false;
  }
  motors_stopped_ = true;
  sent_ = {};
  last_stop_ = Clock::now();
  return true;
}

// A stop is sent again every stop_resend while proximity stays stale: on a noisy link the stop
// itself can be lost, or a corrupted byte of it can be read as a speed.
bool EpuckClient::stop_if_stale() {
  // (A wait ends up to a millisecond before its deadline: SerialPort rounds to milliseconds.)
  const auto now = Clock::now();
  const auto stop_at = stop_deadline();
  if (!port_.is_open() || !stop_at || now + milliseconds(1) < *stop_at) return false;
  if (motors_stopped_) {
    if (now + milliseconds(1) < last_stop_ + stop_resend()) return false;
    if (!write_stop()) return false;
    ++counters_.stop_resends;
    return true;
  }
  if (!write_stop()) return false;
  ++counters_.stale_stops;
  return true;
}

// The moment the motors must stop: proximity older than max_prox_age, or the caller's drive
// deadline (the agent host's own pose turning older than its bound), whichever comes first.
std::optional<Clock::time_point> EpuckClient::stop_deadline() const {
  if (!drive_deadline_) return stop_at_;
  if (!stop_at_) return drive_deadline_;
  return std::min(*stop_at_, *drive_deadline_);
}

Clock::duration EpuckClient::stop_resend() const {
  return std::max<Clock::duration>(milliseconds(10), opt_.max_prox_age / 3);
}

Clock::time_point EpuckClient::guarded(Clock::time_point deadline) const {
  const auto stop_at = stop_deadline();
  if (!stop_at) return deadline;
  const auto at = motors_stopped_ ? std::max(*stop_at, last_stop_ + stop_resend()) : *stop_at;
  if (at >= deadline) return deadline;
  return std::max(at, Clock::now());
}

void EpuckClient::fresh_sample(Clock::time_point t) {
  if (opt_.max_prox_age > Clock::duration::zero()) stop_at_ = t + opt_.max_prox_age;
}

void EpuckClient::reassert_timer() {
  const auto now = Clock::now();
  if (now < reassert_at_) return;
  rearm_watchdog_ = recheck_window_ = true;
  reassert_at_ = now + opt_.reassert_period;
}

void EpuckClient::bad_image(const std::string& why) {
  recheck_window_ = true;  // the next strip sends its window again
  if (++bad_run_ < opt_.garbage_run) return;
  bad_run_ = 0;
  ++counters_.garbage_streams;
  heal_due_ = "garbage stream: " + std::to_string(opt_.garbage_run) +
              " images in a row do not match the camera set up (last: " + why + ")";
}

void EpuckClient::close() {
  port_.close();
  streaming_ = false;
  rx_.clear();
}

void EpuckClient::on_hangup(Io st) {
  if (st != Io::HangUp && st != Io::Error) return;
  ++counters_.hangups;
  error_ = port_.last_error().empty() ? "device hung up" : port_.last_error();
  port_.close();
}

// A drain is a wait like any other: proximity that turns stale meanwhile stops the motors, and
// the stop is resent while it stays stale (the resync's own stop can be lost on a noisy line).
std::size_t EpuckClient::drain(Clock::duration quiet, Clock::duration limit) {
  return port_.drain(quiet, limit, [this] {
    stop_if_stale();
    return guarded(Clock::time_point::max());
  });
}

void EpuckClient::resync() {
  ++counters_.resyncs;
  // A streaming robot never goes quiet: the first drain is short, the stop below ends it.
  counters_.garbage_bytes += drain(std::min<Clock::duration>(opt_.drain_quiet, milliseconds(20)),
                                   std::min<Clock::duration>(opt_.drain_limit, milliseconds(300)));
  // Five zeros: up to four can be swallowed as the arguments of a pending D/P, the fifth ends
  // the batch; in ASCII mode a leading 0x00 is ignored. '\r' then ends any partial line. Then
  // -'s' 0 0 stops a stream our firmware may still send (a host that died while streaming);
  // stock firmware skips the unknown byte and the 0x00 ends that batch.
  // Last, -'D' 0 0: the sample is lost and the drain takes longer than the proximity bound, so
  // the motors stop until the next good poll sends the speeds again.
  static const uint8_t seq[] = {0, 0, 0, 0, 0, '\r', 0x8d, 0, 0, 0, 0xbc, 0, 0, 0, 0, 0};
  const Io st = port_.write_all(seq, sizeof seq, Clock::now() + opt_.reply_timeout);
  if (st != Io::Ok) {
    on_hangup(st);
    return;
  }
  if (!motors_stopped_) last_stop_ = Clock::now();
  motors_stopped_ = true;
  sent_ = {};
  // Lost bytes may have reached the robot as commands: send the window and watchdog again.
  rearm_watchdog_ = recheck_window_ = true;
  counters_.garbage_bytes += drain(opt_.drain_quiet, opt_.drain_limit);
}

bool EpuckClient::ascii(const ser::AsciiCommand& cmd, std::string* reply) {
  const std::string expect = ser::reply_prefix(cmd);
  const auto t0 = Clock::now();
  const Io w = port_.write_all(ser::encode(cmd), Clock::now() + opt_.reply_timeout);
  if (w != Io::Ok) {
    error_ = std::string("cannot send ") + cmd.letter + ": " + to_string(w);
    on_hangup(w);
    return false;
  }
  const auto deadline = Clock::now() + opt_.line_timeout;
  std::string line, part;
  for (;;) {
    Io st = port_.read_line(line, guarded(deadline));
    if (st == Io::Timeout && Clock::now() < deadline) {  // proximity outlived its bound: stop
      part += line;
      if (stop_if_stale()) continue;
    }
    line = part + line;
    part.clear();
    if (st == Io::Timeout && !port_.is_open()) st = Io::HangUp;
    if (st != Io::Ok) {
      error_ = "no '" + expect + "' reply (" + to_string(st) + ")";
      if (st == Io::Timeout) ++counters_.timeouts;
      on_hangup(st);
      return false;
    }
    if (line.compare(0, expect.size(), expect) == 0 && (line.size() == expect.size() || line[expect.size()] == ',')) {
      if (reply) *reply = line;
      const auto rtt = Clock::now() - t0;
      if (!rtt_min_ || rtt < *rtt_min_) rtt_min_ = rtt;
      return true;
    }
    if (!line.empty()) ++counters_.garbage;  // banner text or noise before the answer
  }
}

bool EpuckClient::identify() {
  // The banner of a freshly booted robot and anything else pending was drained by resync().
  std::string vline;
  if (!ascii(ser::AsciiCommand{'V', {}}, &vline)) {
    error_ = "no reply to V on " + opt_.device +
             " (is the robot on and running sercom? stock GCtronic firmware: selector 3): " + error_;
    return false;
  }
  // Stock GCtronic and Webots send a second line "HW version: %X"; BTcom sends none.
  std::string hw;
  const Io st = port_.read_line(hw, Clock::now() + opt_.drain_quiet);
  if (st != Io::Ok) hw.clear();
  auto info = ser::identify(vline, hw);
  if (!info) {
    error_ = "unexpected version reply '" + vline + "': " + info.error().detail;
    return false;
  }
  fw_ = info.value();
  return true;
}

bool EpuckClient::configure_camera() {
  const auto& cam = opt_.camera_config;
  const bool windowed = opt_.strip_rows > 0 && opt_.strip_rows < cam.height && fw_.j_takes_origin();
  rows_ = windowed ? opt_.strip_rows : cam.height;
  strips_ = (cam.height + rows_ - 1) / rows_;
  next_strip_ = 0;
  window_ = cam;
  if (!ascii(cam.command(fw_.j_takes_origin()), nullptr)) {
    error_ = "camera set-up (J) failed: " + error_;
    return false;
  }
  // Stock firmware silently reverts a too-large setting: check what is in effect with I.
  std::string iline;
  if (!ascii(ser::AsciiCommand{'I', {}}, &iline)) {
    error_ = "camera query (I) failed: " + error_;
    return false;
  }
  auto r = ser::parse_reply_line(iline);
  const auto* v = r ? &r->values : nullptr;
  if (!v || v->size() != 5 || (*v)[0] != cam.mode || (*v)[1] != cam.width || (*v)[2] != cam.height ||
      static_cast<std::size_t>((*v)[4]) != ser::Image::pixel_bytes(cam.mode, cam.width, cam.height)) {
    error_ = "the robot did not accept the camera setting (I replied '" + iline + "')";
    return false;
  }
  reset_strip_estimate();
  return true;
}

void EpuckClient::reset_strip_estimate() {
  const auto& cam = opt_.camera_config;
  const bool windowed = strips_ > 1;
  const auto bytes = 3 + ser::Image::pixel_bytes(cam.mode, cam.width, rows_) + (windowed ? 24 : 2);
  strip_time_ = Estimate{};
  strip_time_.add(std::chrono::duration_cast<Clock::duration>(wire_time(bytes) / opt_.time_scale) + milliseconds(2));
  measured_ = Estimate{};
  measured_n_ = 0;
}

bool EpuckClient::shrink_strips() {
  if (rows_ <= 1 || next_strip_ != 0 || !fw_.j_takes_origin() || !opt_.camera) return false;
  rows_ = rows_ / 2;
  strips_ = (opt_.camera_config.height + rows_ - 1) / rows_;
  reset_strip_estimate();
  return true;
}

bool EpuckClient::transact(const ser::Bytes& req, uint8_t* reply, std::size_t n) {
  if (!port_.is_open()) return false;
  if (port_.available() > 0) {  // nothing is owed to us between transactions: noise
    ++counters_.garbage;
    resync();
    if (!port_.is_open()) return false;
  }
  const Io w = port_.write_all(req, Clock::now() + opt_.reply_timeout);
  if (w != Io::Ok) {
    if (w == Io::Timeout) ++counters_.timeouts;
    on_hangup(w);
    return false;
  }
  const auto deadline = Clock::now() + opt_.reply_timeout + wire_time(n) * 3 / 2;
  std::size_t got = 0;
  Io r;
  for (;;) {  // a wait that outlives the proximity bound stops the motors, then goes on
    std::size_t more = 0;
    r = port_.read_exact(reply + got, n - got, guarded(deadline), &more);
    got += more;
    if (r == Io::Timeout && Clock::now() < deadline && stop_if_stale()) continue;
    break;
  }
  if (!port_.is_open()) return false;
  if (r == Io::Timeout) {
    ++counters_.timeouts;
    error_ = "reply timed out after " + std::to_string(got) + " of " + std::to_string(n) + " bytes";
    resync();
    return false;
  }
  if (r != Io::Ok) {
    on_hangup(r);
    return false;
  }
  if (port_.available() > 0) {  // surplus bytes: the reply we read is misaligned
    ++counters_.garbage;
    error_ = "surplus bytes after a reply";
    resync();
    return false;
  }
  return true;
}

bool EpuckClient::plausible(const ser::BinReply& r, Clock::time_point t) const {
  for (auto p : *r.prox)
    if (p < -4096 || p > 4096) return false;
  if (!last_) return true;
  // The firmware clamps speeds to 1000 steps/s: a bigger jump is misaligned bytes.
  const double dt = std::chrono::duration<double>(t - last_->time).count();
  const double limit = 1000.0 * opt_.time_scale * dt * 1.5 + 100.0;
  return std::abs(left_.peek_delta((*r.steps)[0])) <= limit && std::abs(right_.peek_delta((*r.steps)[1])) <= limit;
}

std::optional<Sample> EpuckClient::poll(WheelSpeeds cmd) {
  ser::BinRequest req;
  reassert_timer();
  if (rearm_watchdog_ && fw_.has_watchdog() && opt_.watchdog_ms > 0) req.set_watchdog(opt_.watchdog_ms);
  rearm_watchdog_ = false;
  req.set_speeds(clamp_speed(cmd.left), clamp_speed(cmd.right)).get('N').get('Q');
  motors_stopped_ = false;
  sent_ = {clamp_speed(cmd.left), clamp_speed(cmd.right)};
  const ser::ReplyShape shape{};
  uint8_t buf[20];
  const auto t0 = Clock::now();
  const uint64_t resyncs = counters_.resyncs;
  if (!transact(ser::encode(req), buf, sizeof buf)) return std::nullopt;
  const auto t = Clock::now();
  auto rep = ser::decode_bin_reply(req, buf, sizeof buf, shape);
  if (!rep || !plausible(rep.value(), t)) {
    ++counters_.garbage;
    error_ = "implausible sensor reply";
    if (rep && last_)
      error_ += " (steps " + std::to_string(left_.peek_delta((*rep->steps)[0])) + "/" +
                std::to_string(right_.peek_delta((*rep->steps)[1])) + " in " +
                std::to_string(duration_cast<milliseconds>(t - last_->time).count()) + " ms)";
    resync();
    left_.rebase();
    right_.rebase();
    return std::nullopt;
  }
  // A poll that first resynchronised (bytes left over from garbage: a drain of tens of ms) is
  // not a round trip to plan for: it made the link split images finer for nothing.
  if (counters_.resyncs == resyncs) poll_time_.add(t - t0);
  fresh_sample(t);
  Sample s;
  s.prox = *rep->prox;
  s.steps_left = left_.update((*rep->steps)[0]);
  s.steps_right = right_.update((*rep->steps)[1]);
  s.time = t;
  s.sampled = t0;  // the firmware samples when the request arrives: at most the round trip
  ++counters_.polls;
  last_ = s;
  return s;
}

bool EpuckClient::window_strip(unsigned strip) {
  ser::CameraConfig w = opt_.camera_config;
  if (strips_ > 1) {
    // Centred window of the whole image on the 640x480 sensor, then this strip's rows of it.
    const int x0 = w.x0 >= 0 ? w.x0 : (640 - w.width * w.zoom) / 2;
    const int y0 = w.y0 >= 0 ? w.y0 : (480 - w.height * w.zoom) / 2;
    const unsigned rows = std::min(rows_, w.height - strip * rows_);
    w.x0 = static_cast<int16_t>(x0);
    w.y0 = static_cast<int16_t>(y0 + static_cast<int>(strip * rows_ * w.zoom));
    w.height = static_cast<uint16_t>(rows);
  }
  if (recheck_window_) window_.height = 0;  // a byte may have changed it: send it again
  recheck_window_ = false;
  if (w.height == window_.height && w.x0 == window_.x0 && w.y0 == window_.y0 && w.mode == window_.mode)
    return true;
  if (!ascii(w.command(fw_.j_takes_origin()), nullptr)) return false;
  window_ = w;
  return true;
}

std::optional<ser::Image> EpuckClient::fetch_strip() {
  if (!port_.is_open() || !opt_.camera) return std::nullopt;
  const auto t0 = Clock::now();
  const bool resent = recheck_window_;
  const uint64_t resyncs = counters_.resyncs;
  if (!window_strip(next_strip_)) {
    bad_image("camera window (J) not confirmed: " + error_);
    next_strip_ = 0;
    return std::nullopt;
  }
  const std::size_t n = window_.image_bytes();
  ser::Bytes buf(n);
  ser::BinRequest req;
  req.get('I');
  if (!transact(ser::encode(req), buf.data(), n)) {
    ++counters_.bad_images;
    bad_image("image strip: " + error_);
    next_strip_ = 0;
    return std::nullopt;
  }
  const auto took = Clock::now() - t0;
  auto img = ser::decode_image(buf.data(), n);
  const auto& cam = opt_.camera_config;
  if (!img || img->mode != cam.mode || img->width != cam.width || img->height != window_.height) {
    ++counters_.bad_images;
    error_ = img ? "image strip of unexpected shape (" + std::to_string(img->mode) + ", " +
                       std::to_string(img->width) + "x" + std::to_string(img->height) + ")"
                 : "bad image strip: " + img.error().detail;
    bad_image(error_);
    next_strip_ = 0;
    return std::nullopt;
  }
  good_image();
  // A strip that also sent its window again, or resynchronised first, is not the strip time
  // to plan for.
  if (!resent && counters_.resyncs == resyncs) {
    strip_time_.add(took);
    measured_.add(took);
    ++measured_n_;
  }
  if (next_strip_ == 0) {
    partial_ = ser::Image{cam.mode, static_cast<uint8_t>(cam.width), static_cast<uint8_t>(cam.height), {}};
    partial_.pixels.reserve(ser::Image::pixel_bytes(cam.mode, cam.width, cam.height));
  }
  partial_.pixels.insert(partial_.pixels.end(), img->pixels.begin(), img->pixels.end());
  if (++next_strip_ < strips_) return std::nullopt;
  next_strip_ = 0;
  ++counters_.images;
  return std::move(partial_);
}

bool EpuckClient::start_stream() {
  namespace st = ser::stream;
  const uint8_t flags = static_cast<uint8_t>(st::kProx | st::kSteps | (opt_.camera ? st::kCamera : 0));
  const auto rate = static_cast<uint8_t>(std::clamp<unsigned>(opt_.stream_rate_hz, st::kRateMin, st::kRateMax));
  // A corrupted or lost byte of -'s' starts another rate or flags: the info packet says what
  // is in effect, and -'s' while streaming changes it, so send it again (three tries).
  for (int attempt = 0; attempt < 3; ++attempt) {
    rx_.clear();
    // Always the paced form (our firmware 1.1 without a budget skips the budget byte and
    // answers a version 1 info packet: then it is not paced).
    const Io w = port_.write_all(st::start_command(rate, flags, budget_), Clock::now() + opt_.reply_timeout);
    if (w != Io::Ok) {
      error_ = std::string("cannot start streaming: ") + to_string(w);
      on_hangup(w);
      return false;
    }
    const auto deadline = Clock::now() + opt_.line_timeout;
    uint8_t buf[512];
    bool got_info = false;
    while (!got_info && Clock::now() < deadline) {
      std::size_t got = 0;
      const Io r = port_.read_some(buf, sizeof buf, deadline, &got);
      if (r == Io::HangUp || r == Io::Error) {
        on_hangup(r);
        return false;
      }
      rx_.feed(buf, got);
      while (auto p = rx_.next()) {
        if (p->type != st::Type::Info) continue;
        info_ = st::info(*p);
        if (info_.rate == 0) continue;
        got_info = true;
        break;
      }
    }
    if (!got_info) {
      ++counters_.timeouts;
      error_ = "firmware " + fw_.version + " did not start streaming (no info packet)";
      return false;
    }
    // A rate other than asked on the last try is taken (a firmware may clamp otherwise); other
    // flags are not: no proximity, or no camera, is no stream to use.
    if (info_.flags != flags || (info_.rate != rate && attempt < 2)) {
      ++counters_.garbage;
      error_ = "the robot streams " + std::to_string(info_.rate) + " Hz flags " + std::to_string(info_.flags) +
               ", asked " + std::to_string(rate) + " Hz flags " + std::to_string(flags);
      continue;
    }
    streaming_ = true;
    step_cmd_ = {};
    last_packet_ = Clock::now();
    sensor_n_ = 0;
    clock_base_.reset();
    clock_prev_.reset();
    excess_ = {};
    late_run_ = 0;
    window_start_ = last_packet_;
    window_bytes_ = 0;
    window_gap_ = {};
    last_sensor_.reset();
    drain_until_.reset();
    budget_drain_ = budget_;
    hold_until_ = last_packet_;
    frames_.set_frame_bytes(info_.frame_bytes);
    stream_set_ = info_;
    budgets_in_flight_.clear();
    gaps_at_frame_ = counters_.bad_packets = rx_.seq_gaps() + rx_.bad_crc();
    if (opt_.camera && info_.frame_bytes == 0) camera_off_ = "the firmware streams no camera frames";
    if (opt_.camera && info_.frame_bytes != 0 && info_.frame_bytes != opt_.camera_config.image_bytes()) {
      camera_off_ = "streamed frames of " + std::to_string(info_.frame_bytes) + " bytes, want " +
                    std::to_string(opt_.camera_config.image_bytes());
      // I confirmed the window just before: a byte changed it since. Set it up again, twice at
      // most (a firmware that streams another size for good keeps its camera off).
      if (frame_mismatch_heals_ < 2) {
        ++frame_mismatch_heals_;
        ++counters_.garbage_streams;
        heal_due_ = "garbage stream: " + camera_off_;
      }
    } else {
      frame_mismatch_heals_ = 0;
    }
    return true;
  }
  return false;
}

bool EpuckClient::stream_matches(const ser::stream::Info& i) const {
  const auto& s = stream_set_;
  // A budget change in progress sends two budgets (the drain, then the final one).
  // A new info packet comes only once the frame in progress is complete (serial.md 9), so the
  // info of an earlier -'s' may arrive after the next one was sent: every budget sent since the
  // last info that matched is fine.
  const bool budget_ok = !i.budget || !s.budget || *i.budget == *s.budget || *i.budget == budget_drain_ ||
                         std::find(budgets_in_flight_.begin(), budgets_in_flight_.end(), *i.budget) !=
                             budgets_in_flight_.end();
  return i.rate == s.rate && i.flags == s.flags && i.mode == s.mode && i.width == s.width && i.height == s.height &&
         i.frame_bytes == s.frame_bytes && budget_ok;
}

void EpuckClient::take_packet(const ser::stream::Packet& p, std::optional<Sample>* sample,
                              std::optional<ser::Image>* image) {
  namespace st = ser::stream;
  ++counters_.packets;
  // The arrival rate counts whole packets between two sensor packets' arrivals: exactly what the
  // robot sent between them. (Counting bytes as reads returned them was off by up to a chunk,
  // ~380 bytes behind an 8000 B/s radio: 16 % of a 0.3 s window.)
  window_bytes_ += 6 + p.payload.size();
  const bool gap = rx_.seq_gaps() + rx_.bad_crc() > counters_.bad_packets;
  counters_.bad_packets = rx_.seq_gaps() + rx_.bad_crc();
  switch (p.type) {
    case st::Type::Sensors: {
      const auto s = st::sensors(p);
      if (!s.prox || !s.steps) return;
      Sample out;
      out.prox = *s.prox;
      out.steps_left = left_.update((*s.steps)[0]);
      out.steps_right = right_.update((*s.steps)[1]);
      out.time = Clock::now();
      if (gap) {  // lost packets: the count of sensor packets, and so the robot clock, is lost
        sensor_n_ = 0;
        clock_base_.reset();
        clock_prev_.reset();
    clock_prev_.reset();
      }
      out.sampled = robot_clock(out.time);
      fresh_sample(out.time);
      check_pace(out.time);
      if (last_) stream_gap_ = std::max(stream_gap_, out.time - last_->time);
      last_packet_ = out.time;
      ++counters_.polls;
      last_ = out;
      *sample = out;
      return;
    }
    case st::Type::Image: {
      const uint64_t dropped = frames_.dropped();
      auto img = frames_.add(p, gap);
      const auto& cam = opt_.camera_config;
      const bool misfit = img && opt_.camera && (img->mode != cam.mode || img->width != cam.width || img->height != cam.height);
      if (misfit) ++misfit_frames_;
      counters_.bad_images = frames_.dropped() + misfit_frames_;
      if (frames_.dropped() > dropped || misfit) {
        // A frame lost to line noise (a bad CRC or lost packet since the last frame) says
        // nothing about the set-up; one lost on a clean line does not fit it.
        if (counters_.bad_packets > gaps_at_frame_) bad_run_ = 0;
        else bad_image(misfit ? "a streamed frame of " + std::to_string(img->width) + "x" + std::to_string(img->height)
                              : "a streamed frame that does not fit " + std::to_string(info_.frame_bytes) + " bytes");
        gaps_at_frame_ = counters_.bad_packets;
        if (misfit) return;
      }
      if (img) {
        gaps_at_frame_ = counters_.bad_packets;
        good_image();
        ++counters_.images;
        *image = std::move(img);
      }
      return;
    }
    case st::Type::Info:
      info_ = st::info(p);
      if (info_.rate == 0) streaming_ = false;  // the robot stopped streaming (not asked to)
      frames_.set_frame_bytes(info_.frame_bytes);
      if (streaming_ && stream_matches(info_) && info_.budget && stream_set_.budget && *info_.budget == *stream_set_.budget)
        budgets_in_flight_.clear();  // the newest -'s' is in effect
      if (streaming_ && !stream_matches(info_) && heal_due_.empty()) {  // a byte reached it as -'s' or J
        ++counters_.garbage_streams;
        heal_due_ = "garbage stream: the robot streams " + std::to_string(info_.rate) + " Hz flags " +
                    std::to_string(info_.flags) + " frames of " + std::to_string(info_.frame_bytes) +
                    " bytes, set up " + std::to_string(stream_set_.rate) + " Hz flags " +
                    std::to_string(stream_set_.flags) + " frames of " + std::to_string(stream_set_.frame_bytes);
      }
      return;
    case st::Type::Reply:
      return;  // replies to our setters do not exist; an ASCII reply is not awaited
  }
}

bool EpuckClient::stream_io(WheelSpeeds cmd, Clock::time_point until, std::optional<Sample>* sample,
                            std::optional<ser::Image>* image, bool send_speeds) {
  if (!port_.is_open() || !streaming_) return false;
  if (send_speeds) {
    ser::BinRequest req;
    reassert_timer();
    // Speeds computed from proximity older than the bound (sensor packets lost or late) would
    // start the motors on it: zero until a fresh sensor packet comes.
    const auto stop_at = stop_deadline();
    step_cmd_ = {clamp_speed(cmd.left), clamp_speed(cmd.right)};
    const bool moving = step_cmd_.left != 0 || step_cmd_.right != 0;
    bool stale = stop_at && Clock::now() + milliseconds(1) >= *stop_at;
    if (!stale && moving && !add_lease(req)) stale = true;  // (the deadline passed just now)
    if (stale && lease_mode()) req.set_watchdog(kLeaseEndMs);  // (as write_stop: the lease ends with the stop)
    else if (rearm_watchdog_ && fw_.has_watchdog() && opt_.watchdog_ms > 0) req.set_watchdog(opt_.watchdog_ms);
    rearm_watchdog_ = false;
    if (stale || !moving) lease_end_.reset();
    if (stale) req.set_speeds(0, 0);
    else req.set_speeds(step_cmd_.left, step_cmd_.right);
    const Io w = port_.write_all(ser::encode(req), Clock::now() + opt_.reply_timeout);
    if (w != Io::Ok) {
      if (w == Io::Timeout) ++counters_.timeouts;
      error_ = std::string("cannot send speeds: ") + to_string(w);
      on_hangup(w);
      return false;
    }
    if (stale && !motors_stopped_) {
      ++counters_.stale_stops;
      last_stop_ = Clock::now();
    }
    motors_stopped_ = stale;
    sent_ = stale ? WheelSpeeds{} : step_cmd_;
  }
  uint8_t buf[1024];
  for (;;) {
    if (!renew_lease()) return false;
    std::size_t got = 0;
    // (Awake when the lease is due for renewal, if the deadline has moved past its end.)
    auto wake = guarded(until);
    const bool renewal = lease_outdated() && lease_renew_at_ < wake;
    if (renewal) wake = std::max(lease_renew_at_, Clock::now());
    const Io r = port_.read_some(buf, sizeof buf, wake, &got);
    if (r == Io::HangUp || r == Io::Error) {
      on_hangup(r);
      return false;
    }
    rx_.feed(buf, got);
    const uint64_t polls = counters_.polls;
    while (auto p = rx_.next()) take_packet(*p, sample, image);
    counters_.garbage_bytes = rx_.skipped();
    if (!port_.is_open()) return false;
    if (!streaming_) {
      error_ = "the robot stopped streaming (rebooted?)";
      return false;
    }
    // Stopped on stale proximity and a fresh sensor packet came: this step's speeds go out now,
    // not with the next step (the robot would stand for the rest of the step).
    const auto stop_at = stop_deadline();
    if (motors_stopped_ && counters_.polls > polls && (step_cmd_.left != 0 || step_cmd_.right != 0) &&
        !(stop_at && Clock::now() + milliseconds(1) >= *stop_at)) {
      ser::BinRequest req;
      if (add_lease(req)) {
        req.set_speeds(step_cmd_.left, step_cmd_.right);
        const Io w = port_.write_all(ser::encode(req), Clock::now() + opt_.reply_timeout);
        if (w != Io::Ok) {
          error_ = std::string("cannot send speeds: ") + to_string(w);
          on_hangup(w);
          return false;
        }
        motors_stopped_ = false;
        sent_ = step_cmd_;
        ++counters_.stale_resumes;
      }
    }
    // No sensor packet within the bound: stop the motors. Checked after every read, not only
    // when the wire goes quiet: image packets may keep coming while sensor packets are lost.
    const bool stopped = stop_if_stale();
    if (!port_.is_open()) return false;
    if (r == Io::Timeout && stopped) continue;
    if (r == Io::Timeout && renewal && Clock::now() < until) continue;  // (woke to renew the lease)
    if (r == Io::Timeout || Clock::now() >= until) return true;
  }
}

// Sensor packets leave the robot exactly one period apart (serial.md 9, Schedule): the n-th
// since the stream started was sampled n periods after the first. The smallest arrival - n x
// period seen is the fastest transit. It may rise by 5 % of a period per packet: a robot clock
// slower than the host's (a HIL that cannot keep up with its time scale on a loaded machine,
// a robot's crystal) then still reads as no delay; a radio that backs up delays packets far
// faster (at the wire's pace behind an 8000 B/s radio, 44 % of the time). It is the smallest
// of the last 2 to 4 s only: a robot that stalled (lost time) reads as late for 4 s at most.
Clock::time_point EpuckClient::robot_clock(Clock::time_point arrival) {
  const double period_s = 1.0 / std::max<unsigned>(info_.rate, 1) / opt_.time_scale;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s));
  if (sensor_n_ == 0) {  // the arrival rate is measured from here: the bytes before came at once
    window_start_ = arrival;
    window_bytes_ = 0;
    window_gap_ = {};
    window_bad_ = counters_.bad_packets;
  } else if (last_sensor_) {
    window_gap_ = std::max(window_gap_, arrival - *last_sensor_);
  }
  last_sensor_ = arrival;
  const auto nominal = arrival - period * static_cast<int64_t>(sensor_n_);
  clock_base_ = clock_base_ ? std::min(nominal, *clock_base_ + period / 20) : nominal;
  if (clock_prev_) *clock_prev_ += period / 20;
  const auto base = clock_prev_ ? std::min(*clock_prev_, *clock_base_) : *clock_base_;
  const auto sampled = base + period * static_cast<int64_t>(sensor_n_);
  const uint64_t bucket = 2u * std::max<unsigned>(info_.rate, 1);
  if (sensor_n_ % bucket == bucket - 1) {
    clock_prev_ = clock_base_;
    clock_base_.reset();
  }
  ++sensor_n_;
  excess_ = arrival - sampled;
  return sampled;
}

bool EpuckClient::send_budget(uint8_t b) {
  namespace st = ser::stream;
  // Any command kicks the watchdog: while the motors run, this one renews the lease as well,
  // with the time left (not the last lease's length).
  ser::Bytes bytes;
  ser::BinRequest lease;
  if (lease_end() && add_lease(lease)) bytes = ser::encode(lease);
  const auto start = st::start_command(info_.rate, stream_set_.flags, b);
  bytes.insert(bytes.end(), start.begin(), start.end());
  const Io w = port_.write_all(bytes, Clock::now() + opt_.reply_timeout);
  if (w != Io::Ok) {
    error_ = std::string("cannot send the stream budget: ") + to_string(w);
    on_hangup(w);
    return false;
  }
  if (stream_set_.budget) {
    if (budgets_in_flight_.size() >= 8) budgets_in_flight_.erase(budgets_in_flight_.begin());
    budgets_in_flight_.push_back(*stream_set_.budget);
  }
  budget_ = b;
  stream_set_.budget = b;
  return true;
}

void EpuckClient::reset_window(Clock::time_point now) {
  window_start_ = now;
  window_bytes_ = 0;
  window_gap_ = {};
  window_bad_ = counters_.bad_packets;
}

// Automatic budget. A radio slower than the robot's pace fills its buffer, so every sensor
// packet arrives later than the one before, on the robot's clock.
//
// The start (slow start): the stream begins at stream_start_budget_bps (below the radios the
// thesis measured) and every half robot second in which at least 93 % of the robot's bytes
// arrived and the newest sensor packet is not late, the budget rises by 12 %, up to the wire.
// A radio slower than the pace delivers its own rate from the first byte while its buffer
// fills, so the ramp ends when under 95 % of the bytes arrive over half a second of evenly
// spaced sensor packets (a 12 % step above the radio gives 89 %; a loaded host that reads
// late also sees fewer bytes, but in bursts), or when two packets in a row come over 40 ms
// late with under 97 % arriving. The budget then is 95 % of what arrived, at most the ramp's
// last budget that was carried on time. Behind the HIL's 8000 B/s radio this keeps proximity
// within about 75 ms of its sample from the first second (the old start at 9200 B/s, ended
// by lateness alone, reached 176 ms; a start at the wire's pace 200 ms). The robot's sensor
// schedule restarts on every -'s', always earlier than the old one, which the robot clock's
// minimum takes in its stride.
//
// After it: sensor packets later than max(60 ms, two periods) while clearly fewer bytes arrive
// than the robot sends (under 80 % over at least a second), or still late after two seconds
// of them with any shortfall (over 3 %: a pace measured too high on a host that read in
// bursts): the radio is the bottleneck. Not when a sensor packet came more than three periods
// after the one before in that window: a radio that backs up still delivers every packet, a
// robot or host that stalled does not (it lost that time). A radio within 3 % of the robot's
// pace is not found this way: give stream_budget_bps then.
//
// Either way: drain the radio's buffer at half the arrival rate (for twice the delay), then
// pace at 95 % of the arrival rate and take the robot clock afresh. Lowered only, after the
// start (a reconnect keeps it): a link that got better is not probed.
void EpuckClient::check_pace(Clock::time_point now) {
  namespace st = ser::stream;
  if (!budget_auto_ || !info_.budget || info_.frame_bytes == 0 || !streaming_) return;
  const double scale = opt_.time_scale;
  if (drain_until_) {
    if (now < *drain_until_) return;
    drain_until_.reset();
    if (!send_budget(budget_final_)) return;
    // The radio's buffer is empty now. While it was full the UART waited and sensor packets
    // missed their slots (the firmware does not send them in a burst): take the robot clock
    // afresh.
    sensor_n_ = 0;
    clock_base_.reset();
    clock_prev_.reset();
    late_run_ = 0;
    hold_until_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(2.0 / scale));
    return;
  }
  const double excess_s = std::chrono::duration<double>(excess_).count() * scale;
  const double span_s = std::chrono::duration<double>(now - window_start_).count() * scale;
  const double gap_s = std::chrono::duration<double>(window_gap_).count() * scale;
  const double pace = budget_ ? budget_ * st::kBudgetUnit : 11520.0;
  const double stall_s = 3.0 / std::max<unsigned>(info_.rate, 1);
  if (ramping_) {
    if (gap_s > stall_s) return reset_window(now);  // a stall says nothing of the radio
    const double arriving = span_s > 0 ? static_cast<double>(window_bytes_) / span_s : 0.0;
    ramp_late_ = excess_s > 0.040 ? ramp_late_ + 1 : 0;
    // A radio slower than the pace delivers its own rate from the first packet on, while its
    // buffer fills: a short arrival rate over half a second finds it before proximity is late.
    // (Not when a sensor packet waited over two periods in the window: a host that read late
    // sees fewer bytes for a while too, but not evenly spaced ones; nor when packets were lost
    // to line noise in it: a radio that backs up loses nothing.)
    const bool short_rate = span_s >= 0.5 && arriving < 0.95 * pace && gap_s <= 2.0 * stall_s / 3.0 &&
                            counters_.bad_packets == window_bad_;
    if (short_rate || (ramp_late_ >= 2 && span_s >= 0.3 && arriving < 0.97 * pace)) {
      ramping_ = false;
      return lower_budget(now, arriving, pace, excess_s, ramp_ok_);
    }
    // Late: the window goes on (its rate decides); on time, each half second may raise.
    if (span_s < 0.5 || (ramp_late_ > 0 && span_s < 2.0)) return;
    if (excess_s <= 0.040 && arriving >= 0.93 * pace) {
      ramp_ok_ = budget_;  // carried on time: the most the ramp's end may keep
      const uint8_t next = budget_units(pace * 1.12);
      ramping_ = next != 0;
      ++budget_raises_;
      if (!send_budget(next)) return;
    }
    return reset_window(now);
  }
  const double bound_s = std::max(0.060, 2.0 / std::max<unsigned>(info_.rate, 1));
  late_run_ = excess_s > bound_s ? late_run_ + 1 : 0;
  if ((late_run_ == 0 && span_s > 5.0) || gap_s > stall_s) {
    return reset_window(now);  // keep the rate recent; a stall is not the radio's rate
  }
  if (late_run_ < 3 || now < hold_until_ || span_s < 1.0) return;
  const double arriving = static_cast<double>(window_bytes_) / span_s;
  const bool persistent = late_run_ >= 2u * std::max<unsigned>(info_.rate, 1);  // two seconds late
  if (arriving >= (persistent ? 0.97 : 0.8) * pace) return;  // the link carries what the robot sends
  lower_budget(now, arriving, pace, excess_s);
}

void EpuckClient::lower_budget(Clock::time_point now, double arriving, double pace, double excess_s,
                               uint8_t carried) {
  // (arriving is below the pace, at most the wire: budget_units never gives the wire's 0 here)
  late_run_ = 0;
  reset_window(now);
  budget_final_ = budget_units(0.95 * arriving);
  if (carried != 0) budget_final_ = std::min(budget_final_, carried);
  if (budget_ != 0 && budget_final_ >= budget_) return;
  budget_drain_ = budget_units(0.5 * arriving);
  ++budget_changes_;
  budget_reason_ = "sensor packets " + std::to_string(static_cast<int>(excess_s * 1000 + 0.5)) +
                   " ms late (robot clock) with " + std::to_string(static_cast<int>(arriving + 0.5)) +
                   " B/s arriving of the robot's " + std::to_string(static_cast<int>(pace + 0.5)) +
                   " B/s: the radio backs up; pacing the robot at " + std::to_string(budget_final_ * 100) + " B/s";
  if (!send_budget(budget_drain_)) return;
  drain_until_ = now + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>((2.0 * excess_s + 0.1) / opt_.time_scale));
}

bool EpuckClient::lease_mode() const {
  return opt_.speed_lease && streaming_ && fw_.has_watchdog() && opt_.watchdog_ms > 0;
}

bool EpuckClient::add_lease(ser::BinRequest& req) {
  if (!lease_mode()) return true;
  const auto now = Clock::now();
  double ms = opt_.watchdog_ms;
  if (const auto stop_at = stop_deadline()) {
    const double left = std::chrono::duration<double, std::milli>(*stop_at - now).count() * opt_.time_scale;
    if (!(left >= 1.0)) return false;
    ms = std::min(ms, std::floor(left));
  }
  req.set_watchdog(static_cast<uint16_t>(ms));
  rearm_watchdog_ = false;
  const auto len = duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms / opt_.time_scale));
  lease_end_ = now + len;
  lease_renew_at_ = now + len / 2;
  return true;
}

// A lease shorter than the time to the next speed command (the proximity bound, a slow control
// rate, a short safety.max_pose_age_s) would stop the robot between commands: once half of it
// has run and a fresher sensor packet or pose moved the deadline past its end, a lease alone
// (-'x', 3 bytes) renews it.
bool EpuckClient::lease_outdated() const {
  const auto stop_at = stop_deadline();
  return lease_end_ && !motors_stopped_ && stop_at && *stop_at > *lease_end_ + milliseconds(1);
}

bool EpuckClient::renew_lease() {
  if (!lease_outdated() || Clock::now() + milliseconds(1) < lease_renew_at_) return true;
  ser::BinRequest req;
  if (!add_lease(req)) return true;  // the deadline is here: stop_if_stale stops the motors
  const Io w = port_.write_all(ser::encode(req), Clock::now() + opt_.reply_timeout);
  if (w != Io::Ok) {
    error_ = std::string("cannot renew the speeds' lease: ") + to_string(w);
    on_hangup(w);
    return false;
  }
  ++counters_.lease_renewals;
  return true;
}

bool EpuckClient::stop() {
  if (!port_.is_open()) return false;
  if (streaming_) {  // zero speeds, stop the stream, then the stock stop below
    ser::BinRequest zero;
    // The last lease may have left the watchdog at a few ms: back to link.watchdog_ms, the
    // timeout our host arms (a client that comes next finds what serial.md 5.3 describes).
    if (lease_mode()) zero.set_watchdog(opt_.watchdog_ms);
    zero.set_speeds(0, 0);
    ser::Bytes b = ser::encode(zero);
    const auto s = ser::stream::stop_command();
    b.insert(b.end(), s.begin(), s.end());
    const Io w = port_.write_all(b, Clock::now() + opt_.reply_timeout);
    streaming_ = false;
    sent_ = {};
    if (w != Io::Ok) {
      on_hangup(w);
      return false;
    }
    counters_.garbage_bytes += drain(opt_.drain_quiet, opt_.drain_limit);
    rx_.clear();
  }
  ser::BinRequest req;
  req.set_speeds(0, 0);
  const Io w = port_.write_all(ser::encode(req), Clock::now() + opt_.reply_timeout);
  sent_ = {};
  if (w != Io::Ok) {
    on_hangup(w);
    return false;
  }
  return ascii(ser::AsciiCommand{'S', {}}, nullptr);
}

}  // namespace agent::link
