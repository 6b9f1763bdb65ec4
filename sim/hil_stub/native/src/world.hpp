// world.hpp: the HIL's per-step work for all robots in native code: the paced, faulted link
// into each robot's firmware core (host port), the firmware's executed steps turned into
// differential-drive motion, collisions, the IR readings at their rate and camera frames
// rendered when the firmware asks. The batch simulator drives the same World without
// firmware (advance/resolve/ir/render). Python keeps the ptys, bootloader and servers.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "camera.hpp"
#include "collide.hpp"
#include "firmware_api.hpp"
#include "ir.hpp"
#include "link.hpp"
#include "scene.hpp"

namespace hil {

// Differential drive (thesis eq. 2-7, 2-8): dR, dL scale each wheel's distance per step,
// dB the effective axle; 1.0 = ideal.
struct Drive {
    double dR = 1, dL = 1, dB = 1;
    void advance(Body &b, double steps_left, double steps_right) const;
};

constexpr double kCmPerStep = 3.141592653589793 * 4.1 / 1000;   // wheel 4.1 cm, 1000 steps/rev
constexpr double kAxle = 5.3;                                    // cm

enum class Mode { Boot, Firmware };

struct RobotSetup {
    Body start;
    Drive drive;
    Rgb colour{60, 150, 60};
    double link_rate = 11520;   // bytes per sim second each way
    uint64_t seed = 0;
};

struct ResetEvent {
    int robot;
    double t;
};

class World {
public:
    World(double dt, double robot_radius, int ticks_per_step);
    World(const World &) = delete;
    World &operator=(const World &) = delete;
    ~World();

    // --- set-up (before the first step) ---
    void add_solid(const Solid &s);     // boxes (walls first), then circles
    void set_ir(const IrParams &p);
    void set_camera(const CameraParams &c, const FloorParams &f);
    int add_robot(const RobotSetup &r);
    // Drive robot i's firmware (an epuck_host from the host library at `lib_path`).
    void attach_firmware(int i, const std::string &lib_path, uintptr_t handle);
    void detach_firmware(int i);                  // before the firmware is freed

    // --- the HIL: `n` physics steps, returning early after the step that reaches stop_at ---
    int run(int n, double stop_at, std::vector<ResetEvent> &resets);
    double t() const { return t_; }
    uint64_t steps() const { return steps_; }

    // --- per robot ---
    Body &body(int i) { return bodies_.at(i); }
    const std::vector<Body> &bodies() const { return bodies_; }
    Link &link(int i) { return robot(i).link; }
    Mode mode(int i) { return robot(i).mode; }
    void enter_bootloader(int i) { robot(i).mode = Mode::Boot; }
    void firmware_booted(int i);                  // after power_on: steps counted from now
    std::vector<uint8_t> take_boot_rx(int i);     // bytes the bootloader received
    void push_boot_tx(int i, const uint8_t *d, size_t n);
    uint64_t frames(int i) { return robot(i).frames; }
    // How robot i's sensor is mounted (firmware hal.h EPK_CAM_*: 0 upright, 1 turned +90,
    // 2 turned -90, 3 upside down): its frames are rendered as that sensor delivers them.
    void set_camera_orientation(int i, int o);
    // Sensor faults (tests of `epuck-mas doctor`): IR sensor s reads `reflected` whatever is in
    // front of it (-1: the world decides again); a dead camera delivers black frames.
    void set_ir_stuck(int i, int sensor, int reflected);
    // Robot i's own sensors (world robots[].ir_offsets, ir_gains): what each reflects is
    // multiplied by its gain, then its bias added, as an uncalibrated real sensor reads (K
    // removes the bias).
    void set_ir_offsets(int i, const std::array<int, 8> &offsets, const std::array<double, 8> &gains)
    {
        robot(i).ir_offset = offsets;
        robot(i).ir_gain = gains;
    }
    void set_camera_dead(int i, bool dead) { robot(i).camera_dead = dead; }
    int size() const { return static_cast<int>(robots_.size()); }

    // --- the batch simulator (no firmware) ---
    void advance(int i, double steps_left, double steps_right);
    int resolve() { return collider_.resolve(bodies_); }
    IrReading ir(int i, bool noise);
    void render(int i, const Window &w, bool noise, std::vector<uint8_t> &rgb);

private:
    struct Robot {
        Robot(World *w, int idx, const RobotSetup &s)
            : world(w), index(idx), drive(s.drive), colour(s.colour), link(s.link_rate, s.seed ^ 0x5bd1e995ULL),
              noise(s.seed) {}
        World *world;
        int index;
        Drive drive;
        Rgb colour;
        Link link;
        std::mt19937_64 noise;          // IR and camera noise
        FreeDisc ir_free;
        const FirmwareApi *fw_api = nullptr;
        epuck_host *fw = nullptr;
        Mode mode = Mode::Boot;
        int64_t last_steps[2] = {0, 0};
        std::vector<uint8_t> boot_rx;
        std::deque<uint8_t> boot_tx;
        uint64_t frames = 0;
        int orientation = 0;
        std::array<int, 8> ir_stuck{-1, -1, -1, -1, -1, -1, -1, -1};
        std::array<int, 8> ir_offset{};
        std::array<double, 8> ir_gain{1, 1, 1, 1, 1, 1, 1, 1};
        bool camera_dead = false;
    };
    Robot &robot(int i) { return *robots_.at(i); }
    void ensure_models();
    void step_robot(Robot &r, double t, std::vector<ResetEvent> &resets);
    void read_ir(Robot &r, bool noise, IrReading &out);
    static void frame_cb(void *user, const epuck_host_cam_req *req, uint8_t *dst, size_t n);

    double dt_, radius_;
    int ticks_;
    Scene scene_;
    IrParams ir_params_;
    CameraParams cam_params_;
    FloorParams floor_;
    std::unique_ptr<IrModel> ir_;
    std::unique_ptr<Camera> camera_;
    Collider collider_;
    std::vector<std::unique_ptr<Robot>> robots_;
    std::vector<Body> bodies_;
    double t_ = 0, next_ir_ = 0;
    uint64_t steps_ = 0;
    std::vector<uint8_t> rx_buf_, tx_buf_, rgb_buf_, turned_buf_;
    std::vector<Disc> discs_;
    std::vector<SeenRobot> seen_;
};

}  // namespace hil
