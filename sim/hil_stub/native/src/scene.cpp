// scene.cpp: ray casts (slab method for boxes, quadratic for circles) and distances.
#include "scene.hpp"

#include <algorithm>
#include <cmath>

namespace hil {

Hit cast_box(const Solid &b, double ox, double oz, double dx, double dz)
{
    const double px = ox - b.x, pz = oz - b.z;
    const double u0 = b.c * px + b.s * pz, v0 = -b.s * px + b.c * pz;
    const double du = b.c * dx + b.s * dz, dv = -b.s * dx + b.c * dz;
    const double iu = 1.0 / (du == 0 ? 1e-30 : du), iv = 1.0 / (dv == 0 ? 1e-30 : dv);
    const double t1u = (-b.hx - u0) * iu, t2u = (b.hx - u0) * iu;
    const double t1v = (-b.hz - v0) * iv, t2v = (b.hz - v0) * iv;
    const double tnu = std::min(t1u, t2u), tnv = std::min(t1v, t2v);
    const double tmin = std::max(tnu, tnv);
    const double tmax = std::min(std::max(t1u, t2u), std::max(t1v, t2v));
    Hit h;
    if (tmax >= std::max(tmin, 0.0)) {
        h.t = std::max(tmin, 0.0);
        h.ndot = tnu > tnv ? std::fabs(du) : std::fabs(dv);
    }
    return h;
}

Hit cast_circle(double cx, double cz, double r, double ox, double oz, double dx, double dz)
{
    const double qx = ox - cx, qz = oz - cz;
    const double b = dx * qx + dz * qz;
    const double c = qx * qx + qz * qz - r * r;
    const double disc = b * b - c;
    Hit h;
    if (disc < 0)
        return h;
    const double sq = std::sqrt(disc);
    const double t_near = -b - sq;
    if (t_near >= 0)
        h.t = t_near;
    else if (-b + sq >= 0)
        h.t = 0.0;
    else
        return h;
    const double hx = qx + h.t * dx, hz = qz + h.t * dz;
    h.ndot = std::clamp(std::fabs(hx * dx + hz * dz) / std::max(r, 1e-9), 0.0, 1.0);
    return h;
}

double outline_distance(const Solid &p, double x, double z)
{
    if (p.circle)
        return std::hypot(p.x - x, p.z - z) - p.r;
    const double px = x - p.x, pz = z - p.z;
    const double eu = std::max(std::fabs(p.c * px + p.s * pz) - p.hx, 0.0);
    const double ev = std::max(std::fabs(-p.s * px + p.c * pz) - p.hz, 0.0);
    return std::hypot(eu, ev);
}

double Scene::clearance(double x, double z) const
{
    double d = kInf;
    for (const Solid &p : solids)
        d = std::min(d, outline_distance(p, x, z));
    return std::max(d, 0.0);
}

void Scene::near(double x, double z, double reach, std::vector<int> &out) const
{
    out.clear();
    for (int i = 0; i < static_cast<int>(solids.size()); i++)
        if (outline_distance(solids[i], x, z) < reach)
            out.push_back(i);
}

}  // namespace hil
