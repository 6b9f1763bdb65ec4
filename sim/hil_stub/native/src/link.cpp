// link.cpp: pacing by line-time credit (an idle line banks at most one byte) and faults.
#include "link.hpp"

#include <algorithm>

namespace hil {

double Radio::release(double t, std::mt19937_64 &rng)
{
    if (!enabled)
        return t;
    if (left_ <= 0 || t > free_at_) {         // a full packet, or the radio was idle: a new one
        std::normal_distribution<double> N(0.0, 1.0);
        lat_ = std::max(0.0, latency + (jitter > 0 ? jitter * N(rng) : 0.0));
        left_ = packet_bytes;
    }
    free_at_ = std::max(t, free_at_) + 1.0 / throughput;
    left_--;
    last_ = std::max(last_, free_at_ + lat_);  // packets never overtake each other
    return last_;
}

double Radio::backlog(double t) const
{
    return enabled ? std::max(0.0, (free_at_ - t) * throughput) : 0.0;
}

void Link::put(std::deque<TimedByte> &q, Radio &radio, const uint8_t *data, size_t n, double t, bool applies)
{
    const double delay = applies ? faults.latency_ms / 1000.0 : 0.0;
    const double corrupt = applies ? faults.corrupt_rate : 0.0;
    const double drop = applies ? faults.drop_rate : 0.0;
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::uniform_int_distribution<int> bit(0, 7);
    for (size_t i = 0; i < n; i++) {
        uint8_t b = data[i];
        if (drop > 0 && U(rng_) < drop) {
            stats.dropped++;
            continue;
        }
        if (corrupt > 0 && U(rng_) < corrupt) {
            b ^= static_cast<uint8_t>(1u << bit(rng_));
            stats.corrupted++;
        }
        q.push_back({radio.release(t, rng_) + delay, b});
    }
}

void Link::from_host(const uint8_t *data, size_t n, double t)
{
    put(rx_, radio_rx, data, n, t, faults.rx);
}

void Link::to_robot(double t, double dt, std::vector<uint8_t> &out)
{
    out.clear();
    rx_credit_ += rate_ * dt;
    while (!rx_.empty() && rx_credit_ >= 1.0 && rx_.front().t <= t) {
        out.push_back(rx_.front().b);
        rx_.pop_front();
        rx_credit_ -= 1.0;
    }
    if (rx_.empty() || rx_.front().t > t)
        rx_credit_ = std::min(rx_credit_, 1.0);
    stats.to_robot += out.size();
}

int Link::tx_budget(double dt, double t)
{
    tx_credit_ += rate_ * dt;
    int budget = static_cast<int>(tx_credit_);
    if (radio_tx.enabled) {                   // the radio's buffer is full: the UART waits
        const int room = std::max(0, static_cast<int>(radio_tx.buffer_bytes - radio_tx.backlog(t)));
        if (room < budget) {
            budget = room;
            tx_credit_ = std::min(tx_credit_, room + 1.0);   // no burst when the radio drains
        }
    }
    return budget;
}

void Link::from_robot(const uint8_t *data, size_t n, double t, int budget)
{
    tx_credit_ -= static_cast<double>(n);
    if (static_cast<int>(n) < budget)
        tx_credit_ = std::min(tx_credit_, 1.0);
    if (n == 0)
        return;
    put(tx_air_, radio_tx, data, n, t, faults.tx);
}

void Link::to_host(double t, std::vector<uint8_t> &out)
{
    out.clear();
    while (!tx_air_.empty() && tx_air_.front().t <= t) {
        out.push_back(tx_air_.front().b);
        tx_air_.pop_front();
    }
    stats.to_host += out.size();
}

void Link::clear()
{
    rx_.clear();
    tx_air_.clear();
    rx_credit_ = tx_credit_ = 0;
    radio_rx.clear();
    radio_tx.clear();
}

}  // namespace hil
