// link.cpp: pacing by line-time credit (an idle line banks at most one byte) and faults.
#include "link.hpp"

#include <algorithm>

namespace hil {

void Link::put(std::deque<TimedByte> &q, const uint8_t *data, size_t n, double t, bool applies)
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
        q.push_back({t + delay, b});
    }
}

void Link::from_host(const uint8_t *data, size_t n, double t)
{
    put(rx_, data, n, t, faults.rx);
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

int Link::tx_budget(double dt)
{
    tx_credit_ += rate_ * dt;
    return static_cast<int>(tx_credit_);
}

void Link::from_robot(const uint8_t *data, size_t n, double t, int budget)
{
    tx_credit_ -= static_cast<double>(n);
    if (static_cast<int>(n) < budget)
        tx_credit_ = std::min(tx_credit_, 1.0);
    if (n == 0)
        return;
    put(tx_air_, data, n, t, faults.tx);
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
}

}  // namespace hil
