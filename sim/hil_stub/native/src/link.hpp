// link.hpp: one robot's serial link in sim time, both directions: paced at the UART's byte
// rate, then the radio's faults (drops, bit flips, added latency) per direction.
// Same model as sim/hil_stub/hil_stub/robot/link.py.
#pragma once

#include <cstdint>
#include <deque>
#include <random>
#include <string>
#include <vector>

namespace hil {

struct Faults {
    double corrupt_rate = 0, drop_rate = 0;   // per byte, 0..1
    double latency_ms = 0;                    // added one-way delay, sim ms
    bool rx = true, tx = true;                // directions the faults apply to (rx: host -> robot)
    bool frozen = false;                      // the robot stops responding
};

// The radio between the robot's UART and the host (a Bluetooth SPP link on a real e-puck):
// bytes are carried in packets of up to packet_bytes at `throughput` bytes/s, each packet
// arriving `latency` (+ gaussian jitter, never negative) after its last byte was sent.
// Disabled (the ideal wire): bytes arrive as the UART shifts them out.
struct Radio {
    bool enabled = false;
    double throughput = 0;      // bytes per sim second
    double latency = 0;         // s, one way, per packet
    double jitter = 0;          // s, standard deviation of the per-packet latency
    int packet_bytes = 127;
    double buffer_bytes = 1024; // robot side: the UART waits while this much is queued

    // Release time of a byte handed to the radio at t.
    double release(double t, std::mt19937_64 &rng);
    double backlog(double t) const;   // bytes queued in the radio at t
    void clear() { free_at_ = last_ = 0; left_ = 0; }

private:
    double free_at_ = 0, last_ = 0, lat_ = 0;
    int left_ = 0;
};

struct LinkStats {
    uint64_t to_robot = 0, to_host = 0, corrupted = 0, dropped = 0;
};

struct TimedByte {
    double t;   // release time, sim s
    uint8_t b;
};

class Link {
public:
    Link(double bytes_per_s, uint64_t seed) : rate_(bytes_per_s), rng_(seed) {}

    // host -> robot: queued with the faults; paced out by to_robot().
    void from_host(const uint8_t *data, size_t n, double t);
    bool rx_pending() const { return !rx_.empty(); }
    // Bytes whose last bit has arrived by t, as far as dt more line time allows.
    void to_robot(double t, double dt, std::vector<uint8_t> &out);
    void rx_idle() { rx_credit_ = 1.0; }      // idle line: one byte banked
    // robot -> host: bytes the UART can finish sending in the next dt.
    int tx_budget(double dt, double t);
    void from_robot(const uint8_t *data, size_t n, double t, int budget);
    void to_host(double t, std::vector<uint8_t> &out);
    void clear();

    Faults faults;
    LinkStats stats;
    Radio radio_rx, radio_tx;   // host -> robot, robot -> host

private:
    void put(std::deque<TimedByte> &q, Radio &radio, const uint8_t *data, size_t n, double t, bool applies);

    double rate_;
    std::mt19937_64 rng_;
    std::deque<TimedByte> rx_, tx_air_;
    double rx_credit_ = 0, tx_credit_ = 0;
};

}  // namespace hil
