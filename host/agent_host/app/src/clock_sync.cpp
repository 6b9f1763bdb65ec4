// The clock-offset exchanges of the agent host and the correction of pose ages.
#include "clock_sync.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mas_protocol/clock.hpp"

namespace agent_host::app {

namespace {
constexpr auto kPeriod = std::chrono::seconds(1);            // wall time between exchanges
constexpr auto kTimeout = std::chrono::milliseconds(500);    // wall time a reply may take
constexpr uint32_t kFirstBurst = 4;                          // exchanges at start-up ...
constexpr auto kBurstPeriod = std::chrono::milliseconds(100);  // ... this far apart
constexpr double kFutureSlackS = 0.05;                       // beyond the offset's uncertainty

// Exchanges run once per wall second: at a time scale above 1 the mission-time bounds stretch
// so that they still span 10 (unknown) and 20 (drift) exchanges.
OffsetEstimator::Params params(double scale) {
  OffsetEstimator::Params p;
  p.max_age_s = std::max(p.max_age_s, 10.0 * scale);
  p.drift_span_s = std::max(p.drift_span_s, 20.0 * scale);
  return p;
}

std::string fmt(const char* f, double v) {
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
}  // namespace

ClockSync::ClockSync(const agent::bus::Session& session, const MissionClock& clock, const std::string& prefix,
                     uint16_t robot_id, RejectCounter& rejects)
    : session_(session), clock_(clock), key_(mas::clock::key_clock(prefix)), robot_id_(robot_id), rejects_(rejects),
      estimator_(params(clock.scale())) {
  thread_ = std::thread([this] { loop(); });
}

ClockSync::~ClockSync() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void ClockSync::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    lock.unlock();
    exchange();
    report(clock_.now());
    lock.lock();
    // A quick first window, so that the first estimate is not one exchange's (a busy start-up).
    cv_.wait_for(lock, seq_ < kFirstBurst ? kBurstPeriod : kPeriod, [this] { return stop_; });
  }
}

void ClockSync::exchange() {
  mas::clock::Request req;
  req.robot_id = robot_id_;
  {
    std::lock_guard<std::mutex> lock(mu_);
    req.seq = seq_++;
  }
  req.t1 = clock_.now();
  const std::vector<std::uint8_t> payload = mas::clock::encode(req);
  std::string error = "no reply on " + key_;
  try {
    session_.get(key_, [&](std::string_view, agent::bus::Bytes b, bool is_error) {
      const double t4 = clock_.now();
      if (is_error) return void(error = "error reply on " + key_);
      auto d = mas::clock::decode_reply(b.data, b.size);
      if (!d.ok()) {
        rejects_.reject(mas::bus::reason_name(d.reason), d.detail);
        return void(error = "bad reply: " + d.detail);
      }
      if (d.value.seq != req.seq || d.value.t1 != req.t1) return;  // a late reply to an earlier query
      std::lock_guard<std::mutex> lock(mu_);
      estimator_.add(offset_sample(req.t1, d.value.t2, d.value.t3, t4));
      last_ = *estimator_.best();
      known_ = true;
      error.clear();
    }, kTimeout, agent::bus::Bytes(payload));
  } catch (const std::exception& e) {
    error = std::string("query failed: ") + e.what();
  }
  std::lock_guard<std::mutex> lock(mu_);
  last_error_ = error;
}

void ClockSync::report(double now) {
  OffsetStatus st;
  OffsetSample s;
  std::optional<double> drift;
  std::string error;
  bool known;
  {
    std::lock_guard<std::mutex> lock(mu_);
    st = estimator_.status(now);
    known = known_;
    if (reported_any_ && st == reported_) return;
    reported_any_ = true;
    reported_ = st;
    s = last_;
    drift = estimator_.drift();
    error = last_error_;
  }
  const std::string off = fmt("%+.4f s", s.offset) + fmt(" (round trip %.1f ms)", s.delay * 1000.0);
  if (st == OffsetStatus::Ok)
    log_info("clock offset to the state server: " + off + "; pose ages are corrected by it");
  else if (st == OffsetStatus::Drifting)
    log_warn("clock offset to the state server drifting: " + fmt("%+.2f ms/s", drift.value_or(0) * 1000.0) +
             ", now " + off + "; is a clock being stepped or slewed, or a time scale different?");
  else
    log_warn("clock offset to the state server unknown (" + error + "): pose ages " +
             (known ? "use the last offset " + off : std::string("assume synchronised clocks")));
}

double ClockSync::offset() const {
  std::lock_guard<std::mutex> lock(mu_);
  return known_ ? last_.offset : 0.0;
}

double ClockSync::pose_age(double now, double stamp) {
  double off = 0, slack = kFutureSlackS;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (known_) {
      off = last_.offset;
      slack += last_.delay / 2.0;
    }
  }
  const double age = now + off - stamp;
  if (age < -slack)
    rejects_.reject("future_pose", "pose stamped " + fmt("%.3f s", -age) + " in the future (clock offset " +
                                       fmt("%+.4f s", off) + "): its age is taken as 0");
  return std::max(0.0, age);
}

OffsetStatus ClockSync::status(double now) const {
  std::lock_guard<std::mutex> lock(mu_);
  return estimator_.status(now);
}

std::string ClockSync::describe(double now) const {
  std::lock_guard<std::mutex> lock(mu_);
  const OffsetStatus st = estimator_.status(now);
  if (!known_) return "unknown";
  return fmt("%+.4fs", last_.offset) + fmt(" rtt %.1fms ", last_.delay * 1000.0) + to_string(st);
}

}  // namespace agent_host::app
