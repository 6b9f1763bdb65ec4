// collide.cpp: broad phase (cached per robot), narrow phase against boxes and circles,
// then robot-robot separation, a few passes.
#include "collide.hpp"

#include <algorithm>
#include <cmath>

namespace hil {

namespace {
constexpr double kTol = 1e-6;
constexpr double kBroadMargin = 6.0;   // cm: static solids nearer than this are checked
}  // namespace

bool Collider::surely_clear(Cache &c, const Body &b) const
{
    if (c.free_valid && std::hypot(b.x - c.fx, b.z - c.fz) < c.fr)
        return true;
    const double slack = s_.clearance(b.x, b.z) - r_ - kTol;
    if (slack > 0.5) {
        c.free_valid = true;
        c.fx = b.x; c.fz = b.z; c.fr = slack;
        return true;
    }
    c.free_valid = false;
    return false;
}

bool Collider::push_static(Cache &c, Body &b) const
{
    if (surely_clear(c, b))
        return false;
    if (!(c.near_valid && std::hypot(b.x - c.nx, b.z - c.nz) < 2.0)) {
        c.near.clear();
        for (int k = 0; k < static_cast<int>(s_.solids.size()); k++) {
            const Solid &p = s_.solids[k];
            const double bound = p.circle ? p.r : std::hypot(p.hx, p.hz);
            if (std::hypot(b.x - p.x, b.z - p.z) < r_ + bound + kBroadMargin)
                c.near.push_back(k);
        }
        c.near_valid = true;
        c.nx = b.x; c.nz = b.z;
    }
    bool moved = false;
    for (int k : c.near) {
        const Solid &p = s_.solids[k];
        if (!p.circle) {
            const double px = b.x - p.x, pz = b.z - p.z;
            const double u = p.c * px + p.s * pz, v = -p.s * px + p.c * pz;
            const double cu = std::clamp(u, -p.hx, p.hx), cv = std::clamp(v, -p.hz, p.hz);
            const double du = u - cu, dv = v - cv;
            const double d = std::hypot(du, dv);
            if (d >= r_ - kTol)
                continue;
            double nu, nv, depth;
            if (d > 1e-12) {
                nu = du / d; nv = dv / d; depth = r_ - d;
            } else {   // centre inside the box: leave through the nearest face
                const double ex = p.hx - std::fabs(u), ez = p.hz - std::fabs(v);
                if (ex < ez) {
                    nu = std::copysign(1.0, u); nv = 0.0; depth = ex + r_;
                } else {
                    nu = 0.0; nv = std::copysign(1.0, v); depth = ez + r_;
                }
            }
            b.x += (p.c * nu - p.s * nv) * depth;
            b.z += (p.s * nu + p.c * nv) * depth;
            moved = true;
        } else {
            double dx = b.x - p.x, dz = b.z - p.z;
            double d = std::hypot(dx, dz);
            const double need = r_ + p.r;
            if (d >= need - kTol)
                continue;
            if (d < 1e-12) {
                dx = 1.0; dz = 0.0; d = 1.0;
            }
            b.x += dx / d * (need - d);
            b.z += dz / d * (need - d);
            moved = true;
        }
    }
    return moved;
}

int Collider::resolve(std::vector<Body> &bodies, int passes)
{
    if (cache_.size() != bodies.size())
        cache_.assign(bodies.size(), Cache{});
    int contacts = 0;
    const double r2 = 2 * r_;
    const size_t n = bodies.size();
    for (int pass = 0; pass < passes; pass++) {
        bool any = false;
        for (size_t i = 0; i < n; i++)
            if (push_static(cache_[i], bodies[i])) {
                contacts++;
                any = true;
            }
        for (size_t i = 0; i < n; i++) {
            Body &a = bodies[i];
            for (size_t j = i + 1; j < n; j++) {
                Body &o = bodies[j];
                double dx = o.x - a.x, dz = o.z - a.z;
                if (std::fabs(dx) >= r2 || std::fabs(dz) >= r2)
                    continue;
                double d = std::hypot(dx, dz);
                if (d >= r2 - kTol)
                    continue;
                if (d < 1e-12) {
                    dx = 1.0; dz = 0.0; d = 1.0;
                }
                const double half = (r2 - d) / 2 + kTol;
                a.x -= dx / d * half; a.z -= dz / d * half;
                o.x += dx / d * half; o.z += dz / d * half;
                contacts++;
                any = true;
            }
        }
        if (!any)
            break;
    }
    return contacts;
}

}  // namespace hil
