// camera.cpp: the column ray caster and the wire packing.
#include "camera.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace hil {

namespace {
constexpr double kSensorW = 640, kSensorH = 480;
constexpr double kLensOffset = 3.4;   // cm ahead of the robot centre
constexpr double kRobotRadius = 3.5;

int floordiv(int a, int b)
{
    int q = a / b;
    return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}

// Standard normal draws for pixel noise from a 4096-entry quantile table (12 random bits a
// draw, one engine call per pixel): a discrete, +-3.5 sd truncated Gaussian, ample for 8-bit
// sensor noise and ten times cheaper than std::normal_distribution (profiled: noise was 70 %
// of a 40x40 frame).
const std::array<float, 4096> &normal_table()
{
    static const std::array<float, 4096> table = [] {
        std::array<float, 4096> t{};
        for (int i = 0; i < 4096; i++) {
            // inverse CDF by bisection on erfc (once, at start-up)
            const double p = (i + 0.5) / 4096.0;
            double lo = -10, hi = 10;
            for (int it = 0; it < 100; it++) {
                const double mid = (lo + hi) / 2;
                (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
            }
            t[i] = static_cast<float>((lo + hi) / 2);
        }
        return t;
    }();
    return table;
}

// The table's entry for 12 bits of a random word.
inline double normal12(uint64_t bits)
{
    return normal_table()[static_cast<unsigned>(bits & 4095u)];
}

uint8_t byte(double v)
{
    return static_cast<uint8_t>(std::clamp(std::nearbyint(v), 0.0, 255.0));
}
}  // namespace

Camera::Camera(const Scene &scene, const CameraParams &p, const FloorParams &f)
    : scene_(scene), p_(p), f_(f), focal_((kSensorW / 2) / std::tan(p.hfov / 2))
{
}

void Camera::render(double x, double z, double phi, const std::vector<SeenRobot> &others,
                    const Window &win, std::mt19937_64 *rng, std::vector<uint8_t> &rgb) const
{
    const int W = std::max(0, win.width), H = std::max(0, win.height);
    const int zoom = std::max(1, win.zoom);
    const int x0 = win.x0 < 0 ? floordiv(static_cast<int>(kSensorW) - W * zoom, 2) : win.x0;
    const int y0 = win.y0 < 0 ? floordiv(static_cast<int>(kSensorH) - H * zoom, 2) : win.y0;
    const double ox = x + kLensOffset * std::cos(phi), oz = z + kLensOffset * std::sin(phi);
    const size_t ns = scene_.solids.size(), np = ns + others.size();

    // Per column: ray direction, horizontal length per unit forward, and the solids the ray
    // hits, nearest first (ties keep solid order, as numpy's argmin).
    struct ColHit {
        double t, ndot, height;
        const Rgb *colour;
        size_t k;
    };
    static thread_local std::vector<std::vector<ColHit>> hits;
    static thread_local std::vector<double> dirx, dirz, L, dv;
    hits.resize(W);
    dirx.resize(W); dirz.resize(W); L.resize(W); dv.resize(H);
    for (int c = 0; c < W; c++) {
        const double u = x0 + (c + 0.5) * zoom;
        const double du = (u - kSensorW / 2) / focal_;   // + = image right = robot's right
        const double ang = phi - std::atan(du);
        L[c] = std::sqrt(1.0 + du * du);
        dirx[c] = std::cos(ang);
        dirz[c] = std::sin(ang);
        std::vector<ColHit> &hc = hits[c];
        hc.clear();
        for (size_t k = 0; k < np; k++) {
            const bool solid = k < ns;
            const Hit h = solid ? cast(scene_.solids[k], ox, oz, dirx[c], dirz[c])
                                : cast_circle(others[k - ns].x, others[k - ns].z, kRobotRadius, ox, oz,
                                              dirx[c], dirz[c]);
            if (std::isfinite(h.t))
                hc.push_back({h.t, h.ndot, solid ? scene_.solids[k].height : p_.robot_height,
                              solid ? &scene_.solids[k].colour : &others[k - ns].colour, k});
        }
        std::sort(hc.begin(), hc.end(), [](const ColHit &a, const ColHit &b) {
            return a.t < b.t || (a.t == b.t && a.k < b.k);
        });
    }
    for (int r = 0; r < H; r++)
        dv[r] = (y0 + (r + 0.5) * zoom - kSensorH / 2) / focal_;   // + = image down

    rgb.resize(static_cast<size_t>(W) * H * 3);
    const bool noisy = rng && p_.noise > 0;
    for (int r = 0; r < H; r++) {
        for (int c = 0; c < W; c++) {
            const double t_floor = dv[r] > 0 ? p_.height * L[c] / dv[r] : kInf;
            const ColHit *obj = nullptr;
            for (const ColHit &h : hits[c]) {
                if (h.t > t_floor)
                    break;                              // the floor is nearer than any later hit
                const double hgt = p_.height - dv[r] * (h.t / L[c]);
                if (hgt >= 0.0 && hgt <= h.height) {
                    obj = &h;
                    break;
                }
            }
            Rgb px;
            if (t_floor < (obj ? obj->t : kInf)) {
                px = f_.floor;
                if (f_.checker > 0) {
                    const double fx = ox + t_floor * dirx[c], fz = oz + t_floor * dirz[c];
                    const long long q = static_cast<long long>(std::floor(fx / f_.checker)) +
                                        static_cast<long long>(std::floor(fz / f_.checker));
                    if (((q % 2) + 2) % 2 == 1)
                        px = f_.checker_colour;
                }
            } else if (obj) {
                const double shade = 0.55 + 0.45 * obj->ndot;
                px = {(*obj->colour)[0] * shade, (*obj->colour)[1] * shade, (*obj->colour)[2] * shade};
            } else {
                px = f_.background;
            }
            uint8_t *o = &rgb[(static_cast<size_t>(r) * W + c) * 3];
            const uint64_t bits = noisy ? (*rng)() : 0;
            for (int ch = 0; ch < 3; ch++)
                o[ch] = byte(noisy ? px[ch] + p_.noise * normal12(bits >> (12 * ch)) : px[ch]);
        }
    }
}

void Camera::to_wire(const std::vector<uint8_t> &rgb, int mode, uint8_t *dst, size_t n)
{
    const size_t px = rgb.size() / 3;
    if (mode == 0) {
        for (size_t i = 0; i < px && i < n; i++)
            dst[i] = byte(rgb[3 * i] * 0.299 + rgb[3 * i + 1] * 0.587 + rgb[3 * i + 2] * 0.114);
        return;
    }
    for (size_t i = 0; i < px && 2 * i + 1 < n; i++) {
        const uint16_t v = static_cast<uint16_t>(((rgb[3 * i] >> 3) << 11) | ((rgb[3 * i + 1] >> 2) << 5) |
                                                 (rgb[3 * i + 2] >> 3));
        dst[2 * i] = static_cast<uint8_t>(v >> 8);
        dst[2 * i + 1] = static_cast<uint8_t>(v & 0xff);
    }
}

}  // namespace hil
