// scene.hpp: the world's static solids (walls and boxes as oriented boxes, cylinders as
// circles) and 2-D ray casting against them and against robot discs. Units: cm, radians.
// Same model as sim/hil_stub/hil_stub/sensors/scene.py (the reference the tests compare with).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace hil {

constexpr double kInf = std::numeric_limits<double>::infinity();

using Rgb = std::array<double, 3>;

// One solid. Boxes: centre (x, z), cos/sin of the rotation, half extents. Circles: centre,
// radius. height (cm), colour (sRGB 0..255) and IR reflectivity apply to both.
struct Solid {
    bool circle = false;
    double x = 0, z = 0;
    double c = 1, s = 0, hx = 0, hz = 0;   // boxes
    double r = 0;                           // circles
    double height = 0;
    Rgb colour{0, 0, 0};
    double reflect = 1;
};

// A ray hit: distance along the unit ray (0 when the ray starts inside) and |cos| of the
// incidence angle (shading and IR). t = inf when the ray misses.
struct Hit {
    double t = kInf;
    double ndot = 0;
};

Hit cast_box(const Solid &b, double ox, double oz, double dx, double dz);
Hit cast_circle(double cx, double cz, double r, double ox, double oz, double dx, double dz);
inline Hit cast(const Solid &p, double ox, double oz, double dx, double dz)
{
    return p.circle ? cast_circle(p.x, p.z, p.r, ox, oz, dx, dz) : cast_box(p, ox, oz, dx, dz);
}

// Distance from a point to a solid's outline (0 inside).
double outline_distance(const Solid &p, double x, double z);

// Invariant: boxes (walls first) come before circles in `solids`.
struct Scene {
    std::vector<Solid> solids;
    int n_boxes = 0;

    // Distance (cm) from (x, z) to the nearest static solid (0 inside one; inf if none).
    double clearance(double x, double z) const;
    // Indices of the solids whose outline lies within `reach` of (x, z), boxes then circles.
    void near(double x, double z, double reach, std::vector<int> &out) const;
};

}  // namespace hil
