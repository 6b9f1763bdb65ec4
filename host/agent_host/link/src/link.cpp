// Link supervision and per-step scheduling: polls first, image strips in the remaining time
// only when they fit before the next step and within the proximity-gap bound.
#include "agent_host/link/link.hpp"

#include <algorithm>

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

}  // namespace

Link::Link(LinkOptions opt)
    : opt_(opt), client_(with_auto_rows(opt.client, opt.max_prox_gap)), backoff_(opt.backoff_min) {}

Link::~Link() { shutdown(); }

bool Link::start() {
  stopped_ = false;
  if (!client_.connect()) {
    error_ = client_.last_error();
    state_ = LinkState::Down;
    return false;
  }
  state_ = LinkState::Up;
  return true;
}

void Link::lost(const std::string& why) {
  error_ = why;
  client_.close();
  state_ = LinkState::Reconnecting;
  retry_at_ = Clock::now() + backoff_;
  failures_ = 0;
  last_poll_.reset();
}

void Link::note_poll(Clock::time_point t) {
  if (last_poll_) worst_gap_ = std::max(worst_gap_, t - *last_poll_);
  last_poll_ = t;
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

StepResult Link::step(WheelSpeeds cmd, Clock::time_point next_step) {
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
  }
  if (!poll_into(cmd, out)) {
    out.state = state_;
    return out;
  }
  if (opt_.client.camera) {
    for (;;) {
      const auto now = Clock::now();
      const auto strip = client_.predicted_strip();
      const auto poll = client_.predicted_poll();
      const auto must_end = next_step - poll - opt_.margin;
      if (now + strip > must_end) break;
      if (last_poll_ && now - *last_poll_ + strip > opt_.max_prox_gap) {
        // A strip now would leave the proximity too old: poll first if both still fit.
        if (now + poll + strip > must_end || poll + strip > opt_.max_prox_gap) break;
        if (!poll_into(cmd, out)) break;
        continue;
      }
      ++out.strips;
      auto img = client_.fetch_strip();
      if (img) out.image = std::move(img);
      if (!client_.is_open()) {
        lost("device lost during an image: " + client_.last_error());
        break;
      }
    }
  }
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
