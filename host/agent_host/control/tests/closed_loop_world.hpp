// A small closed-loop world for controller tests: wall segments, IR readings from the Webots
// calibration table along each sensor's ray, frames.md kinematics, and a body that cannot
// enter a wall (the translation of a step that would is refused, the rotation kept).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "agent_host/control/geometry.hpp"
#include "agent_host/control/hybrid_controller.hpp"

namespace closed_loop {

using namespace agent_host::control;

struct Segment {
  double x0, z0, x1, z1;
};

// IR reading for an object `d` cm from the sensor face (the calibration table, linear between).
inline int ir_value(double d) {
  static const double dist[] = {0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0};
  static const double val[] = {4095, 2133, 1466, 601, 384, 235, 158, 120, 104, 67};
  if (d >= 7.0) return 0;
  if (d <= 0.0) return 4095;
  int k = 1;
  while (dist[k] < d) ++k;
  const double t = (d - dist[k - 1]) / (dist[k] - dist[k - 1]);
  return static_cast<int>(val[k - 1] + t * (val[k] - val[k - 1]));
}

class World {
 public:
  World(double width, double length) : w_(width), l_(length) {
    add(0, 0, width, 0);
    add(width, 0, width, length);
    add(width, length, 0, length);
    add(0, length, 0, 0);
  }
  void add(double x0, double z0, double x1, double z1) { segs_.push_back({x0, z0, x1, z1}); }

  // Distance along the ray from (x, z) at angle a to the nearest segment.
  double ray(double x, double z, double a) const {
    const double dx = std::cos(a), dz = std::sin(a);
    double best = std::numeric_limits<double>::infinity();
    for (const Segment& s : segs_) {
      const double ex = s.x1 - s.x0, ez = s.z1 - s.z0;
      const double den = dx * ez - dz * ex;
      if (std::fabs(den) < 1e-12) continue;
      const double t = ((s.x0 - x) * ez - (s.z0 - z) * ex) / den;
      const double u = ((s.x0 - x) * dz - (s.z0 - z) * dx) / den;
      if (t >= 0 && u >= 0 && u <= 1) best = std::min(best, t);
    }
    return best;
  }
  double clearance(double x, double z) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Segment& s : segs_) {
      const double ex = s.x1 - s.x0, ez = s.z1 - s.z0;
      const double t = std::clamp(((x - s.x0) * ex + (z - s.z0) * ez) / (ex * ex + ez * ez), 0.0, 1.0);
      best = std::min(best, std::hypot(x - s.x0 - t * ex, z - s.z0 - t * ez));
    }
    return best;
  }
  IrReadings ir(const Pose2& p) const {
    IrReadings r{};
    for (int k = 0; k < kNumIr; ++k) {
      const double a = p.heading + ir_heading_rad(k);
      const double sx = p.x + kIrRadiusCm * std::cos(a), sz = p.z + kIrRadiusCm * std::sin(a);
      r[k] = ir_value(ray(sx, sz, a));
    }
    return r;
  }
  // Advances `p` by wheel speeds (steps/s) for dt seconds in 10 substeps.
  void drive(Pose2& p, WheelSpeeds s, double dt) const {
    const double vl = s.left * kCmPerStep, vr = s.right * kCmPerStep, h = dt / 10;
    for (int i = 0; i < 10; ++i) {
      const double nx = p.x + (vl + vr) / 2 * std::cos(p.heading) * h;
      const double nz = p.z + (vl + vr) / 2 * std::sin(p.heading) * h;
      if (clearance(nx, nz) >= kBodyRadiusCm) {
        p.x = nx;
        p.z = nz;
      }
      p.heading = wrap_angle(p.heading + (vr - vl) / kAxleCm * h);
    }
  }
  double width() const { return w_; }
  double length() const { return l_; }

 private:
  double w_, l_;
  std::vector<Segment> segs_;
};

// A 1 cm map of the world's size: explored free everywhere (q = 0) except the cells with
// z >= unknown_from_z, left unknown (q = 127) so that they attract the planner.
inline std::vector<std::uint8_t> free_map_with_unknown_beyond(const World& w, double unknown_from_z) {
  const int rows = static_cast<int>(w.width()), cols = static_cast<int>(w.length());
  std::vector<std::uint8_t> occ(static_cast<std::size_t>(rows) * cols, 0);
  for (int i = 0; i < rows; ++i)
    for (int j = static_cast<int>(unknown_from_z); j < cols; ++j) occ[static_cast<std::size_t>(i) * cols + j] = 127;
  return occ;
}

struct Outcome {
  double reached_at_s = -1;        // first time the robot's z passed the goal, -1 never
  std::vector<EscapeEvent> escapes;  // start events
  double max_z = 0;
};

// Steps the controller in the world for up to `seconds` of mission time, the map given once.
inline Outcome run(const World& w, const ControllerParams& params, Pose2 pose, const std::vector<std::uint8_t>& occ,
               double goal_z, double seconds) {
  MapView map;
  map.rows = static_cast<int>(w.width());
  map.cols = static_cast<int>(w.length());
  map.occupancy = occ.data();
  HybridController c(params);
  Outcome r;
  r.max_z = pose.z;
  const int steps = static_cast<int>(seconds * 10);
  for (int k = 0; k < steps; ++k) {
    ControllerInputs in;
    in.pose = pose;
    in.time_s = k * 0.1;
    in.ir = w.ir(pose);
    in.map = k == 0 ? &map : nullptr;
    const ControllerOutputs out = c.step(in);
    if (out.escape_event && out.escape_event->start) r.escapes.push_back(*out.escape_event);
    w.drive(pose, out.speeds, 0.1);
    r.max_z = std::max(r.max_z, pose.z);
    if (pose.z >= goal_z) {
      r.reached_at_s = k * 0.1;
      break;
    }
  }
  return r;
}

}  // namespace closed_loop
