// Sliding-window progress criteria: own new cells, net displacement, repeated avoidance.
#include "agent_host/control/stuck_detector.hpp"

#include <algorithm>
#include <cmath>

namespace agent_host::control {

std::string stuck_trigger_names(unsigned bits) {
  std::string s;
  auto add = [&](unsigned b, const char* n) {
    if (bits & b) s += (s.empty() ? "" : "+") + std::string(n);
  };
  add(kStuckNoNewCells, "no_new_cells");
  add(kStuckNoDisplacement, "no_displacement");
  add(kStuckRepeatedAvoidance, "repeated_avoidance");
  return s;
}

std::string validate(const StuckParams& p) {
  auto ok = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!ok(p.window_s) || !ok(p.displacement_window_s) || !ok(p.avoid_window_s))
    return "windows must be finite and >= 0 s";
  if (p.window_s > 3600 || p.displacement_window_s > 3600 || p.avoid_window_s > 3600)
    return "windows must be at most 3600 s";
  if (p.min_new_cells < 0) return "min_new_cells must be >= 0";
  if (p.footprint_half_cells < 0 || p.footprint_half_cells > 64) return "footprint_half_cells must be in 0..64";
  if (!ok(p.min_displacement_cm) || !ok(p.avoid_radius_cm)) return "distances must be finite and >= 0";
  if (!(p.max_avoid_fraction > 0 && p.max_avoid_fraction <= 1)) return "max_avoid_fraction must be in (0, 1]";
  return {};
}

void StuckDetector::configure(const StuckParams& params, const MapView& grid) {
  p_ = params;
  rows_ = grid.rows;
  cols_ = grid.cols;
  cell_ = grid.cell_size;
  ox_ = grid.origin_x;
  oz_ = grid.origin_z;
  covered_.assign(static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_), 0);
  cells_ = 0;
  reset();
}

void StuckDetector::reset() {
  hist_.clear();
  last_new_cells_ = 0;
  last_disp_ = 0.0;
  last_avoid_ = 0.0;
}

// The newest sample at or before t; the oldest one when t lies before it. update() asks only
// once the history spans the window (t_now - front.t >= w), but t_now - w can still round to just
// below front.t (7.54 and 22.54 with w = 15): that front sample is the one meant (it segfaulted
// on a null here, seen in batch runs).
const StuckDetector::Sample* StuckDetector::at_or_before(double t) const {
  const Sample* s = hist_.empty() ? nullptr : &hist_.front();
  for (const Sample& h : hist_) {
    if (h.t > t) break;
    s = &h;
  }
  return s;
}

unsigned StuckDetector::update(double t, const Pose2& pose, bool avoiding) {
  if (!p_.enabled || !std::isfinite(t) || !std::isfinite(pose.x) || !std::isfinite(pose.z)) return 0;
  // Own footprint: the (2h+1)^2 cells centred on the robot's cell.
  const double fi = std::floor((pose.x - ox_) / cell_), fj = std::floor((pose.z - oz_) / cell_);
  if (std::fabs(fi) < 1e6 && std::fabs(fj) < 1e6 && !covered_.empty()) {
    const int ci = static_cast<int>(fi), cj = static_cast<int>(fj), h = p_.footprint_half_cells;
    for (int i = std::max(ci - h, 0); i <= std::min(ci + h, rows_ - 1); ++i)
      for (int j = std::max(cj - h, 0); j <= std::min(cj + h, cols_ - 1); ++j) {
        std::uint8_t& c = covered_[static_cast<std::size_t>(i) * cols_ + j];
        if (!c) {
          c = 1;
          ++cells_;
        }
      }
  }
  if (avoiding) ++avoid_;
  if (!hist_.empty() && t < hist_.back().t) hist_.clear();  // the clock went back: start over
  hist_.push_back({t, pose.x, pose.z, cells_, avoid_});
  const double longest = std::max({p_.window_s, p_.displacement_window_s, p_.avoid_window_s});
  while (hist_.size() > 2 && hist_[1].t <= t - longest) hist_.pop_front();

  unsigned bits = 0;
  const double span = t - hist_.front().t;
  if (p_.window_s > 0 && p_.min_new_cells > 0 && span >= p_.window_s) {
    const Sample* s = at_or_before(t - p_.window_s);
    last_new_cells_ = cells_ - s->cells;
    if (last_new_cells_ < p_.min_new_cells) bits |= kStuckNoNewCells;
  }
  if (p_.displacement_window_s > 0 && p_.min_displacement_cm > 0 && span >= p_.displacement_window_s) {
    const Sample* s = at_or_before(t - p_.displacement_window_s);
    last_disp_ = std::hypot(pose.x - s->x, pose.z - s->z);
    if (last_disp_ < p_.min_displacement_cm) bits |= kStuckNoDisplacement;
  }
  if (p_.avoid_window_s > 0 && p_.avoid_radius_cm > 0 && span >= p_.avoid_window_s) {
    const Sample* s = at_or_before(t - p_.avoid_window_s);
    std::size_t n = 0;
    double radius = 0.0;
    for (auto it = hist_.rbegin(); it != hist_.rend() && &*it != s; ++it, ++n)
      radius = std::max(radius, std::hypot(it->x - pose.x, it->z - pose.z));
    last_avoid_ = n ? static_cast<double>(avoid_ - s->avoid) / static_cast<double>(n) : 0.0;
    if (last_avoid_ > p_.max_avoid_fraction && radius < p_.avoid_radius_cm) bits |= kStuckRepeatedAvoidance;
  }
  return bits;
}

}  // namespace agent_host::control
