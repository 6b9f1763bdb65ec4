// Link supervision and per-step scheduling: polls first, image strips in the remaining time
// only when they fit before the next step and within the proximity-gap bound.
#include "agent_host/link/link.hpp"

#include <unistd.h>

#include <algorithm>
#include <thread>

namespace agent::link {

const char* to_string(LinkState s) {
  switch (s) {
    case LinkState::Up: return "up";
    case LinkState::Reconnecting: return "reconnecting";
    default: return "down";
  }
}

namespace {

// Rows per strip such that two strips and a poll fit in the proximity gap (auto setting).
unsigned auto_strip_rows(const ClientOptions& c, Clock::duration gap) {
  const auto& cam = c.camera_config;
  const double row_bytes = static_cast<double>(mas::serial::Image::pixel_bytes(cam.mode, cam.width, 1));
  const double budget_s = std::chrono::duration<double>(gap).count() / 2.0 - 0.004;
  const double bytes = budget_s / mas::serial::kSecondsPerByte - 30.0;  // J line, header, reply
  const int rows = static_cast<int>(bytes / row_bytes);
  return static_cast<unsigned>(std::clamp(rows, 1, static_cast<int>(cam.height)));
}

ClientOptions with_auto_rows(ClientOptions c, Clock::duration gap) {
  if (c.strip_rows == 0) c.strip_rows = auto_strip_rows(c, gap);
  return c;
}

// The client stops the motors when proximity gets older than the gap bound (wall clock).
ClientOptions with_prox_bound(ClientOptions c, Clock::duration gap) {
  if (c.max_prox_age == Clock::duration::zero()) c.max_prox_age = gap;
  return c;
}

}  // namespace

// In a time-scaled HIL run the pty moves time_scale x 11520 bytes per wall second, so the
// wall-clock gap holds time_scale times more bytes.
Link::Link(LinkOptions opt)
    : opt_(opt),
      client_(with_prox_bound(
          with_auto_rows(opt.client, std::chrono::duration_cast<Clock::duration>(opt.max_prox_gap * opt.client.time_scale)),
          opt.max_prox_gap)),
      backoff_(opt.backoff_min) {}

Link::~Link() { shutdown(); }

bool Link::start(Clock::duration patience, const std::function<bool()>& cancelled) {
  stopped_ = false;
  const auto give_up = Clock::now() + patience;
  auto wait = opt_.backoff_min;
  for (;;) {
    if (client_.connect()) {
      state_ = LinkState::Up;
      return true;
    }
    error_ = client_.last_error();
    // A path that does not exist will not appear by waiting (rfcomm bind creates it at once).
    const bool missing = ::access(opt_.client.device.c_str(), F_OK) != 0;
    if (missing || Clock::now() + wait > give_up || (cancelled && cancelled())) break;
    const auto until = Clock::now() + wait;
    while (Clock::now() < until && !(cancelled && cancelled())) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    wait = std::min(wait * 2, opt_.backoff_max);
  }
  state_ = LinkState::Down;
  stopped_ = true;  // nothing was commanded: no stop owed on the way out
  return false;
}

void Link::lost(const std::string& why) {
  error_ = why;
  // No proximity until the reconnect: stand still. Twice: the port closes next, so a stop lost
  // or corrupted on a noisy line is not sent again (the firmware's watchdog is the last resort).
  if (client_.is_open() && client_.write_stop()) client_.write_stop();
  client_.close();
  state_ = LinkState::Reconnecting;
  retry_at_ = Clock::now() + backoff_;
  failures_ = 0;
  last_poll_.reset();
}

void Link::note_poll(Clock::time_point t) {
  if (last_poll_ && t <= *last_poll_) return;  // the same streamed sample seen again
  if (last_poll_) {
    const auto gap = t - *last_poll_;
    worst_gap_ = std::max(worst_gap_, gap);
    if (gap > opt_.stale_after) ++late_polls_;
  }
  last_poll_ = t;
}

// The client found the robot's camera or stream set-up changed under it (a garbage stream):
// set everything up again on the open link, or reconnect if the robot does not take it.
void Link::heal_if_due() {
  if (state_ != LinkState::Up || !client_.heal_due()) return;
  const std::string why = client_.heal_due_reason();
  if (!client_.reestablish(why)) {
    lost("set-up again after a " + why + " failed: " + client_.last_error());
    return;
  }
  images_blocked_ = false;  // the camera was set up afresh: measure again
  pending_sample_.reset();
}

bool Link::poll_into(WheelSpeeds cmd, StepResult& out) {
  ++out.polls;
  auto s = client_.poll(cmd);
  if (!s) {
    if (!client_.is_open()) {
      lost("device lost: " + client_.last_error());
    } else if (++failures_ >= opt_.failures_to_reconnect) {
      lost(std::to_string(failures_) + " failed polls in a row: " + client_.last_error());
    }
    return false;
  }
  failures_ = 0;
  note_poll(s->time);
  if (!out.sample) out.sample = s;
  return true;
}

// Greedy schedule for the rest of the step: a strip is started only if it ends before the next
// step's poll and leaves room for a poll within the proximity-gap bound; a mid-step poll is
// inserted when stopping now would make the next step's poll too late.
std::string Link::camera_off_reason() const {
  if (!opt_.client.camera) return "";
  if (!client_.camera_off_reason().empty()) return client_.camera_off_reason();
  if (!images_blocked_) return "";
  return "image strips cannot fit between polls within the proximity bound (poll round trip " +
         std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(client_.predicted_poll()).count()) +
         " ms wall): " + polling_reason() + "; the round trip is checked again every " +
         std::to_string(std::chrono::duration_cast<std::chrono::seconds>(opt_.recheck_blocked).count()) + " s";
}

// What decides whether streaming would have helped.
std::string Link::polling_reason() const {
  if (client_.streaming()) return "";
  const auto& fw = client_.firmware();
  if (fw.has_streaming() && opt_.client.stream_rate_hz == 0)
    return "polling forced (link.stream_rate_hz = 0) on our firmware, which can stream";
  if (fw.kind == mas::serial::FirmwareKind::Ours) return "our firmware " + fw.version + " cannot stream";
  return std::string(mas::serial::to_string(fw.kind)) + " firmware, no streaming";
}

void Link::block_images(Clock::duration strip) {
  images_blocked_ = true;
  ++blocked_count_;
  blocked_poll_ = client_.predicted_poll();
  blocked_strip_ = strip;
  recheck_at_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(opt_.recheck_blocked / opt_.client.time_scale);
}

// The camera went off because a strip and two polls did not fit the proximity gap. Polls go
// on, so their round trip is known now; a strip costs what it cost then, less the round trips
// it had then (two when strips are windowed: J, then -'I'), plus today's. When that fits 80 %
// of the gap, strips are tried again (measured afresh: if they still do not fit, the camera
// goes off again).
void Link::recheck_blocked() {
  if (!images_blocked_ || Clock::now() < recheck_at_) return;
  recheck_at_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(opt_.recheck_blocked / opt_.client.time_scale);
  const auto poll = client_.predicted_poll();
  const int trips = client_.strips_per_image() > 1 ? 2 : 1;
  const auto strip = std::max(blocked_strip_ - trips * blocked_poll_, Clock::duration::zero()) + trips * poll;
  if ((strip + 2 * poll + opt_.margin) * 5 > opt_.max_prox_gap * 4) return;
  images_blocked_ = false;
  ++resumed_;
  client_.remeasure_strips();
}

// Streaming: send the speeds and take what arrived; the newest sensor sample is this step's.
void Link::stream_poll(WheelSpeeds cmd, StepResult& out) {
  ++out.polls;
  std::optional<Sample> s;
  std::optional<mas::serial::Image> img;
  if (!client_.stream_io(cmd, Clock::now(), &s, &img)) {
    lost(client_.is_open() ? client_.last_error() : "device lost: " + client_.last_error());
    client_.close();
    return;
  }
  if (!s) s = pending_sample_;
  pending_sample_.reset();
  if (img) out.image = std::move(img);
  if (s) {
    failures_ = 0;
    note_poll(s->time);
    out.sample = s;
    return;
  }
  if (client_.stream_silence() <= opt_.client.reply_timeout) return;
  if (++failures_ >= opt_.failures_to_reconnect) {
    lost(std::to_string(failures_) + " steps without a sensor packet");
  } else if (failures_ == 1) {
    // A robot that stopped streaming unasked (a command byte corrupted into a stop or a reset,
    // its last info packet lost) still answers: set it up again on the open link at once; a
    // reconnect follows only if that fails or the stream stays silent.
    client_.request_heal("stream silent for " +
                         std::to_string(static_cast<int>(
                             std::chrono::duration<double, std::milli>(client_.stream_silence()).count() + 0.5)) +
                         " ms");
  }
}

void Link::fill_step(WheelSpeeds cmd, Clock::time_point next_step, bool start_image, StepResult& out) {
  if (stopped_ || state_ != LinkState::Up) return;
  heal_if_due();
  if (state_ != LinkState::Up) {
    out.state = state_;
    return;
  }
  if (client_.streaming()) {  // read packets until the next step; nothing to schedule
    std::optional<Sample> s;
    std::optional<mas::serial::Image> img;
    if (!client_.stream_io(cmd, next_step - opt_.margin, &s, &img, false)) {
      lost(client_.last_error());
      client_.close();
      out.state = state_;
      return;
    }
    if (s) {
      note_poll(s->time);
      pending_sample_ = s;
    }
    if (img && start_image && !out.image) out.image = std::move(img);
    out.state = state_;
    return;
  }
  if (!opt_.client.camera || !out.sample) return;
  if (!start_image && !client_.image_in_progress()) return;
  const auto gap = opt_.max_prox_gap;
  // A measured strip that cannot fit between two polls: use thinner strips from the next image.
  // (Before two strips are measured the estimate from the byte count stands in: it is a lower
  // bound, so a strip it cannot fit will not fit measured either.)
  const auto strip_mean = client_.measured_strips() >= 2 ? client_.measured_strip() : client_.predicted_strip();
  recheck_blocked();
  if (!client_.image_in_progress() && !images_blocked_ && strip_mean + 2 * client_.predicted_poll() + opt_.margin > gap) {
    if (client_.shrink_strips()) ++shrinks_;
    else block_images(strip_mean);  // even the thinnest strip does not fit: proximity comes first
  }
  bool image_done = false;  // at most one image per step; the gap-keeping polls still run
  const unsigned strips_before = out.strips;
  while (state_ == LinkState::Up && last_poll_) {
    const auto now = Clock::now();
    const auto strip = client_.predicted_strip();
    const auto poll = client_.predicted_poll();
    const auto must_end = next_step - poll - opt_.margin;
    const bool late_if_stop = next_step + poll - *last_poll_ > gap;
    const auto end = now + strip;
    const bool strip_ok = !image_done && !images_blocked_ && end <= must_end && end + poll - *last_poll_ <= gap &&
                          (!late_if_stop || end + poll <= must_end);
    if (strip_ok) {
      ++out.strips;
      auto img = client_.fetch_strip();
      if (!client_.is_open()) lost("device lost during an image: " + client_.last_error());
      if (img) {
        out.image = std::move(img);
        image_done = true;
      }
      continue;
    }
    // Stopping now would make the next step's poll too late: poll once more, as late as the
    // bound allows (waiting for that moment), unless we just did (no spinning). This poll may
    // run into the next step: that step's poll then simply follows it.
    if (late_if_stop && now - *last_poll_ > poll + opt_.margin) {
      if (!poll_into(cmd, out)) break;
      continue;
    }
    if (late_if_stop) {
      const auto poll_at = *last_poll_ + gap - poll - opt_.margin;
      if (poll_at > now + opt_.margin && poll_at < next_step) {
        std::this_thread::sleep_until(poll_at);
        if (!poll_into(cmd, out)) break;
        continue;
      }
    }
    break;
  }
  if (out.strips == strips_before && state_ == LinkState::Up) client_.relax_strip_estimate();
  out.state = state_;
}

StepResult Link::poll_step(WheelSpeeds cmd) {
  StepResult out;
  if (stopped_) return out;
  if (state_ != LinkState::Up) {
    if (Clock::now() < retry_at_) {
      out.state = state_;
      return out;
    }
    if (!client_.connect()) {
      error_ = "reconnect failed: " + client_.last_error();
      backoff_ = std::min(backoff_ * 2, opt_.backoff_max);
      retry_at_ = Clock::now() + backoff_;
      state_ = LinkState::Reconnecting;
      out.state = state_;
      return out;
    }
    backoff_ = opt_.backoff_min;
    state_ = LinkState::Up;
    images_blocked_ = false;  // the camera was set up afresh: measure again
    pending_sample_.reset();
  }
  if (client_.streaming()) stream_poll(cmd, out);
  else poll_into(cmd, out);
  out.state = state_;
  return out;
}

bool Link::shutdown() {
  if (stopped_) return true;
  stopped_ = true;
  if (!client_.is_open() && !client_.connect()) {
    error_ = "could not reach the robot to stop it: " + client_.last_error();
    state_ = LinkState::Down;
    return false;
  }
  const bool ok = client_.stop();
  if (!ok) error_ = "robot did not confirm the stop: " + client_.last_error();
  client_.close();
  state_ = LinkState::Down;
  return ok;
}

}  // namespace agent::link
