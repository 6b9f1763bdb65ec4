#include "obs_outbox.hpp"

#include <algorithm>

#include "mas_protocol/bus.hpp"

namespace agent_host::app {

ObsOutbox::ObsOutbox(std::uint16_t robot_id, std::uint32_t epoch, ObsOutboxOptions opts)
    : robot_id_(robot_id), epoch_(epoch), opts_(opts) {
  opts_.capacity = std::max<std::size_t>(opts_.capacity, 1);
}

void ObsOutbox::sent(std::uint32_t seq, std::vector<std::uint8_t> bytes, double now) {
  std::uint32_t dropped_seq = 0;
  bool dropped = false;
  {
    std::lock_guard<std::mutex> g(mu_);
    if (q_.size() >= opts_.capacity) {
      dropped_seq = q_.front().seq;
      dropped = true;
      q_.pop_front();
      ++c_.dropped;
    }
    q_.push_back(Entry{seq, std::move(bytes), now});
  }
  if (dropped)
    log_warn("observation outbox full (" + std::to_string(opts_.capacity) + "): seq " +
             std::to_string(dropped_seq) + " given up unacknowledged, " + std::to_string(counts().dropped) +
             " so far (is the state server down?)");
}

void ObsOutbox::on_ack(const std::uint8_t* data, std::size_t size, RejectCounter& rejects) {
  auto r = mas::bus::decode_as<mas::bus::ObsAck>(data, size);
  if (!r.ok()) {
    rejects.reject(mas::bus::reason_name(r.reason), "observation acknowledgement: " + r.detail);
    return;
  }
  const mas::bus::ObsAck& a = r.value;
  if (a.robot_id != robot_id_) {
    rejects.reject("bad_value", "observation acknowledgement for robot " + std::to_string(a.robot_id) +
                                            " on robot " + std::to_string(robot_id_) + "'s key");
    return;
  }
  if (a.obs_epoch != epoch_) return;  // about an earlier incarnation, or not yet taken ours
  std::lock_guard<std::mutex> g(mu_);
  ++c_.acks;
  auto keep = std::remove_if(q_.begin(), q_.end(), [&](const Entry& e) { return a.covers(epoch_, e.seq); });
  c_.acked += static_cast<std::uint64_t>(q_.end() - keep);
  q_.erase(keep, q_.end());
}

std::vector<std::vector<std::uint8_t>> ObsOutbox::due(double now) {
  std::vector<std::vector<std::uint8_t>> out;
  std::lock_guard<std::mutex> g(mu_);
  for (Entry& e : q_) {
    if (out.size() >= opts_.max_resends) break;
    if (now - e.last_sent < opts_.resend_after_s) continue;
    e.last_sent = now;
    out.push_back(e.bytes);
    ++c_.resent;
  }
  return out;
}

ObsOutbox::Counts ObsOutbox::counts() const {
  std::lock_guard<std::mutex> g(mu_);
  Counts c = c_;
  c.pending = q_.size();
  return c;
}

}  // namespace agent_host::app
