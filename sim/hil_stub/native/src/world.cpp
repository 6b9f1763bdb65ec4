// world.cpp: the step loop (same order as the Python reference loop in hil_stub/stub.py:
// every robot's link and firmware, then collisions, then IR at its rate).
#include "world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hil {

void Drive::advance(Body &b, double steps_left, double steps_right) const
{
    if (steps_left == 0 && steps_right == 0)
        return;
    const double sl = steps_left * kCmPerStep * dL;
    const double sr = steps_right * kCmPerStep * dR;
    const double ds = (sr + sl) / 2;
    const double dphi = (sr - sl) / (dB * kAxle);
    const double mid = b.phi + dphi / 2;
    b.x += ds * std::cos(mid);
    b.z += ds * std::sin(mid);
    // Python's (a + pi) % 2pi - pi: the result of % takes the divisor's sign.
    double w = std::fmod(b.phi + dphi + M_PI, 2 * M_PI);
    if (w < 0)
        w += 2 * M_PI;
    b.phi = w - M_PI;
}

World::World(double dt, double robot_radius, int ticks_per_step)
    : dt_(dt), radius_(robot_radius), ticks_(ticks_per_step), collider_(scene_, robot_radius)
{
    if (!(dt > 0) || !(robot_radius > 0) || ticks_per_step < 1)
        throw std::invalid_argument("World: dt, robot_radius and ticks_per_step must be positive");
}

World::~World()
{
    for (auto &r : robots_)
        if (r->fw && r->fw_api)
            r->fw_api->set_camera(r->fw, nullptr, nullptr);   // the firmware may outlive us
}

void World::add_solid(const Solid &s)
{
    if (!s.circle && scene_.n_boxes != static_cast<int>(scene_.solids.size()))
        throw std::logic_error("World: boxes must be added before circles");
    scene_.solids.push_back(s);
    if (!s.circle)
        scene_.n_boxes++;
    ir_.reset();
    camera_.reset();
    collider_.forget();
}

void World::set_ir(const IrParams &p)
{
    ir_params_ = p;
    ir_.reset();
}

void World::set_camera(const CameraParams &c, const FloorParams &f)
{
    cam_params_ = c;
    floor_ = f;
    camera_.reset();
}

void World::ensure_models()
{
    if (!ir_)
        ir_ = std::make_unique<IrModel>(scene_, ir_params_);
    if (!camera_)
        camera_ = std::make_unique<Camera>(scene_, cam_params_, floor_);
}

int World::add_robot(const RobotSetup &s)
{
    const int i = static_cast<int>(robots_.size());
    robots_.push_back(std::make_unique<Robot>(this, i, s));
    bodies_.push_back(s.start);
    collider_.forget();
    return i;
}

void World::attach_firmware(int i, const std::string &lib_path, uintptr_t handle)
{
    Robot &r = robot(i);
    if (!handle)
        throw std::invalid_argument("attach_firmware: null firmware handle");
    r.fw_api = &FirmwareApi::load(lib_path);
    r.fw = reinterpret_cast<epuck_host *>(handle);
    r.fw_api->set_camera(r.fw, &World::frame_cb, &r);
    r.last_steps[0] = r.fw_api->motor_steps(r.fw, 0);
    r.last_steps[1] = r.fw_api->motor_steps(r.fw, 1);
}

void World::detach_firmware(int i)
{
    Robot &r = robot(i);
    if (r.fw)
        r.fw_api->set_camera(r.fw, nullptr, nullptr);
    r.fw = nullptr;
    r.mode = Mode::Boot;
}

void World::firmware_booted(int i)
{
    Robot &r = robot(i);
    if (r.fw) {
        r.last_steps[0] = r.fw_api->motor_steps(r.fw, 0);
        r.last_steps[1] = r.fw_api->motor_steps(r.fw, 1);
    }
    r.mode = Mode::Firmware;
}

std::vector<uint8_t> World::take_boot_rx(int i)
{
    std::vector<uint8_t> out;
    out.swap(robot(i).boot_rx);
    return out;
}

void World::push_boot_tx(int i, const uint8_t *d, size_t n)
{
    robot(i).boot_tx.insert(robot(i).boot_tx.end(), d, d + n);
}

void World::set_camera_orientation(int i, int o)
{
    if (o < 0 || o > 3)
        throw std::invalid_argument("camera orientation: 0 upright, 1 +90, 2 -90, 3 upside down");
    robot(i).orientation = o;
}

void World::set_ir_stuck(int i, int sensor, int reflected)
{
    if (sensor < 0 || sensor > 7 || reflected < -1 || reflected > 4095)
        throw std::invalid_argument("ir stuck: sensor 0..7, reflected 0..4095 (-1 clears)");
    robot(i).ir_stuck[sensor] = reflected;
}

namespace {
// Turn an RGB image (rows x cols x 3) counter-clockwise by k quarter turns (numpy's rot90).
void rot90(const std::vector<uint8_t> &src, int rows, int cols, int k, std::vector<uint8_t> &dst)
{
    dst.resize(src.size());
    const int orows = (k % 2) ? cols : rows, ocols = (k % 2) ? rows : cols;
    for (int i = 0; i < orows; i++)
        for (int j = 0; j < ocols; j++) {
            int r, c;
            if (k == 1) { r = j; c = cols - 1 - i; }
            else if (k == 3) { r = rows - 1 - j; c = i; }
            else { r = rows - 1 - i; c = cols - 1 - j; }
            for (int ch = 0; ch < 3; ch++)
                dst[(static_cast<size_t>(i) * ocols + j) * 3 + ch] = src[(static_cast<size_t>(r) * cols + c) * 3 + ch];
        }
}
}  // namespace

void World::frame_cb(void *user, const epuck_host_cam_req *req, uint8_t *dst, size_t n)
{
    Robot &r = *static_cast<Robot *>(user);
    World &w = *r.world;
    const int zoom = std::max<int>(1, req->zoom);
    if (r.camera_dead) {
        std::fill(dst, dst + n, uint8_t{0});
    } else if (r.orientation == 0) {
        w.render(r.index, {req->width, req->height, zoom, req->x0, req->y0}, true, w.rgb_buf_);
        Camera::to_wire(w.rgb_buf_, req->mode, dst, n);
    } else {
        // The scene upright, then turned as the sensor delivers it. A turned sensor's window
        // spans the scene's other axis: its offsets from the sensor's centre swap axes (their
        // signs are kept, so an off-centre window on a turned sensor is approximate).
        const bool quarter = r.orientation != 3;
        Window up{req->width, req->height, zoom, req->x0, req->y0};
        if (quarter) {
            const int dx = req->x0 < 0 ? 0 : req->x0 - (640 - req->width * zoom) / 2;
            const int dy = req->y0 < 0 ? 0 : req->y0 - (480 - req->height * zoom) / 2;
            up = Window{req->height, req->width, zoom, std::max(0, (640 - req->height * zoom) / 2 + dy),
                        std::max(0, (480 - req->width * zoom) / 2 + dx)};
        }
        w.render(r.index, up, true, w.rgb_buf_);
        rot90(w.rgb_buf_, up.height, up.width, r.orientation == 1 ? 1 : r.orientation == 2 ? 3 : 2, w.turned_buf_);
        Camera::to_wire(w.turned_buf_, req->mode, dst, n);
    }
    r.frames++;
}

void World::step_robot(Robot &r, double t, std::vector<ResetEvent> &resets)
{
    Link &link = r.link;
    if (link.faults.frozen) {               // bytes arrive and are lost; nothing is sent
        link.to_robot(t, dt_, rx_buf_);
        link.tx_budget(dt_, t);
        link.from_robot(nullptr, 0, t, 1);
        return;
    }
    if (link.rx_pending()) {
        link.to_robot(t, dt_, rx_buf_);
    } else {
        link.rx_idle();
        rx_buf_.clear();
    }
    if (r.mode == Mode::Boot || !r.fw) {
        r.boot_rx.insert(r.boot_rx.end(), rx_buf_.begin(), rx_buf_.end());
    } else {
        const FirmwareApi &fw = *r.fw_api;
        if (!rx_buf_.empty())
            fw.uart_in(r.fw, rx_buf_.data(), rx_buf_.size());
        fw.run(r.fw, static_cast<uint32_t>(ticks_));
        if (fw.reset_requested(r.fw)) {
            uint8_t tail[4096];             // what the firmware queued before RESET()
            const size_t k = fw.uart_out(r.fw, tail, sizeof tail);
            r.boot_tx.insert(r.boot_tx.end(), tail, tail + k);
            r.mode = Mode::Boot;
            resets.push_back({r.index, t});
        } else {
            const int64_t s0 = fw.motor_steps(r.fw, 0), s1 = fw.motor_steps(r.fw, 1);
            if (s0 != r.last_steps[0] || s1 != r.last_steps[1]) {
                r.drive.advance(bodies_[r.index], static_cast<double>(s0 - r.last_steps[0]),
                                static_cast<double>(s1 - r.last_steps[1]));
                r.last_steps[0] = s0;
                r.last_steps[1] = s1;
            }
        }
    }
    const int budget = link.tx_budget(dt_, t);
    tx_buf_.clear();
    if (budget > 0) {
        while (!r.boot_tx.empty() && static_cast<int>(tx_buf_.size()) < budget) {
            tx_buf_.push_back(r.boot_tx.front());
            r.boot_tx.pop_front();
        }
        if (static_cast<int>(tx_buf_.size()) < budget && r.mode == Mode::Firmware && r.fw) {
            const size_t have = tx_buf_.size();
            tx_buf_.resize(budget);
            const size_t k = r.fw_api->uart_out(r.fw, tx_buf_.data() + have, budget - have);
            tx_buf_.resize(have + k);
        }
    }
    link.from_robot(tx_buf_.data(), tx_buf_.size(), t, budget);
}

void World::read_ir(Robot &r, bool noise, IrReading &out)
{
    discs_.clear();
    for (int j = 0; j < size(); j++)
        if (j != r.index)
            discs_.push_back({bodies_[j].x, bodies_[j].z, radius_, kRobotIrGain});
    const Body &b = bodies_[r.index];
    out = ir_->read(b.x, b.z, b.phi, discs_, r.ir_free, noise ? &r.noise : nullptr);
}

int World::run(int n, double stop_at, std::vector<ResetEvent> &resets)
{
    ensure_models();
    const double ir_period = 1.0 / ir_params_.rate_hz;
    IrReading reading;
    int done = 0;
    while (done < n) {
        steps_++;
        done++;
        t_ = static_cast<double>(steps_) * dt_;
        for (auto &r : robots_)
            step_robot(*r, t_, resets);
        collider_.resolve(bodies_);
        if (t_ >= next_ir_) {
            next_ir_ += ir_period;
            for (auto &r : robots_) {
                read_ir(*r, true, reading);
                if (r->fw)
                    for (unsigned s = 0; s < 8; s++)
                        r->fw_api->set_ir(r->fw, s, reading.ambient[s],
                                          r->ir_stuck[s] >= 0 ? r->ir_stuck[s]
                                                              : std::clamp(static_cast<int>(std::lround(reading.reflected[s] * r->ir_gain[s])) +
                                                                               r->ir_offset[s], 0, 4095));
            }
        }
        if (t_ >= stop_at)
            break;
    }
    return done;
}

void World::advance(int i, double steps_left, double steps_right)
{
    robot(i).drive.advance(bodies_.at(i), steps_left, steps_right);
}

IrReading World::ir(int i, bool noise)
{
    ensure_models();
    IrReading out;
    read_ir(robot(i), noise, out);
    return out;
}

void World::render(int i, const Window &w, bool noise, std::vector<uint8_t> &rgb)
{
    ensure_models();
    Robot &r = robot(i);
    seen_.clear();
    for (int j = 0; j < size(); j++)
        if (j != i)
            seen_.push_back({bodies_[j].x, bodies_[j].z, robots_[j]->colour});
    const Body &b = bodies_[i];
    camera_->render(b.x, b.z, b.phi, seen_, w, noise ? &r.noise : nullptr, rgb);
}

}  // namespace hil
