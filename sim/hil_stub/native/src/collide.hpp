// collide.hpp: robots (discs) against the static solids and each other, by positional
// projection: after resolve() no disc overlaps a solid by more than kTol cm.
// Same model as sim/hil_stub/hil_stub/physics/collide.py.
#pragma once

#include <vector>

#include "scene.hpp"

namespace hil {

// Pose of one robot: x, z in cm (arena frame), phi in rad, wrapped to [-pi, pi).
struct Body {
    double x = 0, z = 0, phi = 0;
};

class Collider {
public:
    Collider(const Scene &scene, double radius) : s_(scene), r_(radius) {}
    int resolve(std::vector<Body> &bodies, int passes = 4);
    void forget() { cache_.clear(); }

private:
    struct Cache {
        bool near_valid = false;
        double nx = 0, nz = 0;
        std::vector<int> near;       // broad phase, refreshed after 2 cm of motion
        bool free_valid = false;
        double fx = 0, fz = 0, fr = 0;   // a disc known to be free of static solids
    };
    bool surely_clear(Cache &c, const Body &b) const;
    bool push_static(Cache &c, Body &b) const;

    const Scene &s_;
    double r_;
    std::vector<Cache> cache_;
};

}  // namespace hil
