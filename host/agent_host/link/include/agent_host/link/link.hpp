// The robot link as the control loop sees it: one call per control step polls the sensors,
// sends the speeds, fills the rest of the step with image strips (with extra polls so the
// proximity is never older than max_prox_gap), and reconnects with back-off when the robot is
// lost.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "agent_host/link/epuck_client.hpp"

namespace agent::link {

// Same codes as the telemetry `link` field (protocol/bus.md).
enum class LinkState : uint8_t { Down = 0, Up = 1, Reconnecting = 2 };
const char* to_string(LinkState s);

struct LinkOptions {
  ClientOptions client;
  Clock::duration backoff_min = std::chrono::milliseconds(250);  // first retry after a loss
  Clock::duration backoff_max = std::chrono::seconds(8);         // doubling stops here
  unsigned failures_to_reconnect = 3;   // consecutive failed polls that declare the link lost
  // Wall-clock bound on the time between two proximity samples while images stream (the
  // executable converts it from mission time); strips are sized for it (client.time_scale).
  Clock::duration max_prox_gap = std::chrono::milliseconds(90);
  Clock::duration margin = std::chrono::milliseconds(5);  // slack kept before the next step
  Clock::duration stale_after = std::chrono::milliseconds(100);  // a poll gap beyond this is late
  // Polling with the camera off because strips did not fit: the round trip is checked again
  // this often (robot time; client.time_scale converts it), and the camera comes back on when
  // a strip and two polls fit in 80 % of max_prox_gap (hysteresis: a round trip just at the
  // bound does not turn it on and off).
  Clock::duration recheck_blocked = std::chrono::seconds(3);
};

struct StepResult {
  std::optional<Sample> sample;             // fresh sample of this step (none if the poll failed)
  std::optional<mas::serial::Image> image;  // an image completed during this step
  LinkState state = LinkState::Down;
  unsigned polls = 0, strips = 0;           // transactions done in this step
};

class Link {
 public:
  explicit Link(LinkOptions opt);
  ~Link();

  // First connection, retried with back-off for up to `patience` (an RFCOMM link takes a few
  // seconds to come up, a robot may still be booting) unless `cancelled()` turns true. False
  // when the device does not exist, or does not answer in time; the reason is in last_error().
  bool start(Clock::duration patience = Clock::duration::zero(), const std::function<bool()>& cancelled = {});
  // One control step: poll with `cmd`, then image strips until `next_step` (wall clock). While
  // the link is down this only retries the connection when its back-off has expired.
  StepResult step(WheelSpeeds cmd, Clock::time_point next_step) {
    StepResult r = poll_step(cmd);
    fill_step(cmd, next_step, true, r);
    return r;
  }
  // The two halves of step(), so a controller can run in between and the rest of the step's
  // polls carry its fresh command: poll_step polls (or retries the connection); fill_step
  // fetches image strips until next_step, starting a new image only if `start_image`.
  StepResult poll_step(WheelSpeeds cmd);
  void fill_step(WheelSpeeds cmd, Clock::time_point next_step, bool start_image, StepResult& out);
  // Zero speeds and close. Reopens the device once if the link was down (stock firmware has
  // no watchdog). Idempotent.
  bool shutdown();

  LinkState state() const { return state_; }
  const LinkCounters& counters() const { return client_.counters(); }
  const mas::serial::FirmwareInfo& firmware() const { return client_.firmware(); }
  const std::string& last_error() const { return error_; }
  // Largest gap between consecutive good polls seen so far (wall clock).
  Clock::duration worst_prox_gap() const { return std::max(worst_gap_, client_.stream_worst_gap()); }
  // Polls that came more than stale_after after the previous one (the proximity went stale).
  uint64_t late_polls() const { return late_polls_; }
  // Times the strips were made thinner because a measured strip did not fit the gap.
  unsigned strip_shrinks() const { return shrinks_; }
  // True once even one-row strips were measured too slow for max_prox_gap: images then come
  // only when the relaxed estimate lets a strip through (the link's round trip is too long).
  bool images_blocked() const { return images_blocked_; }
  // Times the camera was switched off that way, and back on after the round trip improved.
  unsigned images_blocked_count() const { return blocked_count_; }
  unsigned images_resumed() const { return resumed_; }
  // True while the robot streams (our firmware): no poll round trips, images in the gaps.
  bool streaming() const { return client_.streaming(); }
  // Why the camera is not running although it was asked for; empty while it runs.
  std::string camera_off_reason() const;
  // Why this link polls instead of streaming (stock firmware, ours without streaming, or
  // polling forced); empty while it streams.
  std::string polling_reason() const;
  Clock::duration backoff() const { return backoff_; }
  const EpuckClient& client() const { return client_; }
  // EpuckClient::set_drive_deadline: the caller's bound on driving (its pose age).
  void set_drive_deadline(std::optional<Clock::time_point> t) { client_.set_drive_deadline(t); }

 private:
  bool poll_into(WheelSpeeds cmd, StepResult& out);
  void stream_poll(WheelSpeeds cmd, StepResult& out);
  std::optional<Sample> pending_sample_;  // streamed while fill_step waited
  void lost(const std::string& why);
  void heal_if_due();
  void note_poll(Clock::time_point t);

  LinkOptions opt_;
  EpuckClient client_;
  LinkState state_ = LinkState::Down;
  std::string error_;
  unsigned failures_ = 0;
  Clock::duration backoff_;
  Clock::time_point retry_at_{};
  std::optional<Clock::time_point> last_poll_;
  Clock::duration worst_gap_{};
  uint64_t late_polls_ = 0;
  unsigned shrinks_ = 0;
  bool images_blocked_ = false;
  unsigned blocked_count_ = 0, resumed_ = 0;
  Clock::duration blocked_poll_{}, blocked_strip_{};  // estimates when the camera went off
  Clock::time_point recheck_at_{};
  void block_images(Clock::duration strip);
  void recheck_blocked();
  bool stopped_ = false;
};

}  // namespace agent::link
