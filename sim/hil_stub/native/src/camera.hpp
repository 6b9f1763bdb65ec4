// camera.hpp: what an e-puck's camera sees for a J window, as an RGB image or wire bytes.
// Pinhole model of the 640x480 sensor, one ray cast per column, rows pick the first solid
// whose height range holds the ray, else the checkered floor, else the background.
// Same model as sim/hil_stub/hil_stub/sensors/camera.py.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "scene.hpp"

namespace hil {

struct CameraParams {
    double hfov = 0.3839724354387525;   // rad over the full 640 px sensor (22 deg)
    double height = 3.0;                // cm, lens above the floor
    double noise = 2.0;                 // std of additive pixel noise, 8-bit levels
    double robot_height = 5.0;          // cm, other e-pucks
};

struct FloorParams {
    Rgb floor{190, 190, 185};
    double checker = 10.0;              // cm, 0 = plain floor
    Rgb checker_colour{150, 185, 150};
    Rgb background{120, 120, 125};
};

// Another robot as the camera sees it.
struct SeenRobot {
    double x, z;
    Rgb colour;
};

struct Window {
    int width = 40, height = 40, zoom = 8, x0 = -1, y0 = -1;   // x0/y0 < 0: centred
};

class Camera {
public:
    Camera(const Scene &scene, const CameraParams &p, const FloorParams &f);
    // uint8 RGB, row-major [height][width][3].
    void render(double x, double z, double phi, const std::vector<SeenRobot> &others,
                const Window &w, std::mt19937_64 *rng, std::vector<uint8_t> &rgb) const;
    // grey (mode 0, 1 byte/px) or RGB565 big-endian (mode 1) from an RGB image.
    static void to_wire(const std::vector<uint8_t> &rgb, int mode, uint8_t *dst, size_t n);

private:
    const Scene &scene_;
    CameraParams p_;
    FloorParams f_;
    double focal_;
};

}  // namespace hil
