// ir.cpp: IR ray casting and the calibration response.
#include "ir.hpp"

#include <algorithm>
#include <cmath>

namespace hil {

namespace {
const double kHeadingsDeg[8] = {-17.0, -46.0, -90.0, -151.0, 151.0, 90.0, 46.0, 17.0};
constexpr double kSensorRadius = 3.5;
// Webots calibration of the real e-puck (reference section 2): distance cm -> value.
const double kTableD[10] = {0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0};
const double kTableV[10] = {4095, 2133, 1466, 601, 384, 235, 158, 120, 104, 67};
constexpr double kRobotRadius = 3.5;

uint16_t adc(double v)
{
    return static_cast<uint16_t>(std::clamp(std::nearbyint(v), 0.0, 4095.0));
}
}  // namespace

IrModel::IrModel(const Scene &scene, const IrParams &p) : scene_(scene), p_(p)
{
    const int n = std::max(1, p.rays);
    const double half = p.aperture / 2;
    for (int j = 0; j < n; j++) {
        double off = n > 1 ? -half + 2 * half * j / (n - 1) : 0.0;
        double rel = (half > 0 && n > 1) ? off / half : 0.0;
        offsets_.push_back(off);
        weights_.push_back(1.0 - 0.3 * rel * rel);   // the cone is brightest on its axis
    }
}

double IrModel::response(double d, double fade_to)
{
    if (d <= kTableD[9]) {
        if (d <= kTableD[0])
            return kTableV[0];
        int k = 1;
        while (kTableD[k] < d)
            k++;
        const double f = (d - kTableD[k - 1]) / (kTableD[k] - kTableD[k - 1]);
        return kTableV[k - 1] + f * (kTableV[k] - kTableV[k - 1]);
    }
    return kTableV[9] * std::clamp((fade_to - d) / (fade_to - kTableD[9]), 0.0, 1.0);
}

bool IrModel::distances(double x, double z, double phi, const std::vector<Disc> &others,
                        FreeDisc &free, std::vector<double> &d, std::vector<double> &gain) const
{
    const double reach = kSensorRadius + p_.fade_to + 0.5;
    const int n = static_cast<int>(offsets_.size());
    d.assign(8 * n, kInf);
    gain.assign(8 * n, 0.0);
    static thread_local std::vector<int> cand;
    cand.clear();
    if (!(free.valid && std::hypot(x - free.x, z - free.z) < free.r - reach)) {
        scene_.near(x, z, reach, cand);
        free = {true, x, z, scene_.clearance(x, z)};
    }
    static thread_local std::vector<const Disc *> near_robots;
    near_robots.clear();
    for (const Disc &o : others)
        if (std::hypot(o.x - x, o.z - z) < reach + kRobotRadius)
            near_robots.push_back(&o);
    if (cand.empty() && near_robots.empty())
        return false;
    bool any = false;
    for (int s = 0; s < 8; s++) {
        const double hs = kHeadingsDeg[s] * M_PI / 180.0;
        const double sx = x + kSensorRadius * std::cos(phi + hs);
        const double sz = z + kSensorRadius * std::sin(phi + hs);
        for (int j = 0; j < n; j++) {
            const double a = phi + hs + offsets_[j];
            const double dx = std::cos(a), dz = std::sin(a);
            double best = kInf, g = 0.0;   // first nearest wins, as numpy's argmin
            for (int k : cand) {
                const Hit h = cast(scene_.solids[k], sx, sz, dx, dz);
                if (h.t < best) {
                    best = h.t;
                    g = scene_.solids[k].reflect;
                }
            }
            for (const Disc *o : near_robots) {
                const Hit h = cast_circle(o->x, o->z, o->r, sx, sz, dx, dz);
                if (h.t < best) {
                    best = h.t;
                    g = o->gain;
                }
            }
            d[s * n + j] = best;
            gain[s * n + j] = g;
            any = any || std::isfinite(best);
        }
    }
    return any;
}

IrReading IrModel::read(double x, double z, double phi, const std::vector<Disc> &others,
                        FreeDisc &free, std::mt19937_64 *rng) const
{
    static thread_local std::vector<double> d, gain;
    IrReading out;
    std::normal_distribution<double> N(0.0, 1.0);
    auto draw = [&]() { return rng ? N(*rng) : 0.0; };
    const bool any = distances(x, z, phi, others, free, d, gain);
    const int n = static_cast<int>(offsets_.size());
    if (any) {
        for (int s = 0; s < 8; s++) {
            double value = -1, dist = kInf;
            for (int j = 0; j < n; j++) {
                const double v = response(std::min(d[s * n + j], 1e6), p_.fade_to) * gain[s * n + j] * weights_[j];
                if (v > value) {
                    value = v;
                    dist = d[s * n + j];
                }
            }
            const double rel = p_.noise_near + (p_.noise - p_.noise_near) * std::clamp(dist / kTableD[9], 0.0, 1.0);
            out.reflected[s] = adc(value * (1.0 + rel * draw()));
        }
    }
    for (int s = 0; s < 8; s++)
        out.ambient[s] = adc(p_.ambient + p_.ambient_noise * draw());
    return out;
}

}  // namespace hil
