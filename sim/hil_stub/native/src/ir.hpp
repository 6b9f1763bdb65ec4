// ir.hpp: the e-puck's 8 IR proximity sensors: rays from the body edge, the reference's
// calibration table, noise and ambient light. Output is what epuck_host_set_ir takes.
// Same model as sim/hil_stub/hil_stub/sensors/ir.py.
#pragma once

#include <array>
#include <random>
#include <vector>

#include "scene.hpp"

namespace hil {

struct IrParams {
    double noise = 0.10, noise_near = 0.02;   // relative std at 7 cm / at contact
    double ambient = 3800, ambient_noise = 4;  // ADC counts
    int rays = 5;                              // per sensor, over the aperture
    double aperture = 0.5235987755982988;      // rad, full cone
    double fade_to = 10;                       // cm
    double rate_hz = 64;
};

struct IrReading {
    std::array<uint16_t, 8> ambient{};
    std::array<uint16_t, 8> reflected{};
};

// A disc (x, z, radius) known to hold no static solid, remembered per robot between reads.
struct FreeDisc {
    bool valid = false;
    double x = 0, z = 0, r = 0;
};

// Another robot as the sensors see it: a disc with an IR gain.
constexpr double kRobotIrGain = 0.7;
struct Disc {
    double x, z, r, gain;
};

class IrModel {
public:
    IrModel(const Scene &scene, const IrParams &p);
    // Per-ray distance (cm) to the nearest solid and its gain; returns false when no solid
    // is within reach (every ray misses).
    bool distances(double x, double z, double phi, const std::vector<Disc> &others,
                   FreeDisc &free, std::vector<double> &d, std::vector<double> &gain) const;
    IrReading read(double x, double z, double phi, const std::vector<Disc> &others,
                   FreeDisc &free, std::mt19937_64 *rng) const;
    static double response(double d, double fade_to);
    const IrParams &params() const { return p_; }

private:
    const Scene &scene_;
    IrParams p_;
    std::vector<double> offsets_, weights_;
};

}  // namespace hil
