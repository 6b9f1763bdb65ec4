// Geodesic cell term: the map pooled into blocks, walls grown, Dijkstra from the robot's block
// (8-connected, diagonal steps sqrt 2 long), each block pulling along its path's first leg.
#include "agent_host/control/geodesic.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <queue>
#include <utility>

namespace agent_host::control {

std::string validate(const GeodesicParams& p) {
  if (!(p.block_cm > 0) || !std::isfinite(p.block_cm)) return "geodesic.block_cm must be > 0";
  if (!(p.obstacle_p > 0 && p.obstacle_p <= 1)) return "geodesic.obstacle_p must be in (0, 1]";
  if (p.inflate < 0 || p.inflate > 8) return "geodesic.inflate must be in 0..8";
  if (!(p.lookahead_cm >= 0) || !std::isfinite(p.lookahead_cm)) return "geodesic.lookahead_cm must be >= 0";
  if (!(p.peer_share >= 0 && p.peer_share <= 1)) return "geodesic.peer_share must be in [0, 1]";
  if (!(p.min_fill >= 0 && p.min_fill <= 1)) return "geodesic.min_fill must be in [0, 1]";
  if (p.fill_radius < 0 || p.fill_radius > 8) return "geodesic.fill_radius must be in 0..8";
  if (!(p.goal_force >= 0) || !std::isfinite(p.goal_force)) return "geodesic.goal_force must be >= 0";
  if (!(p.sum_weight >= 0) || !std::isfinite(p.sum_weight)) return "geodesic.sum_weight must be >= 0";
  if (!(p.goal_min_charge >= 0 && p.goal_min_charge <= 1)) return "geodesic.goal_min_charge must be in [0, 1]";
  if (!(p.goal_turn_cm >= 0) || !std::isfinite(p.goal_turn_cm)) return "geodesic.goal_turn_cm must be >= 0";
  if (!(p.goal_spread_cm >= 0) || !std::isfinite(p.goal_spread_cm)) return "geodesic.goal_spread_cm must be >= 0";
  if (!(p.switch_cm >= 0) || !std::isfinite(p.switch_cm)) return "geodesic.switch_cm must be >= 0";
  if (!(p.hold_s >= 0) || !std::isfinite(p.hold_s)) return "geodesic.hold_s must be >= 0";
  if (!std::isfinite(p.release_cm) || !(p.release_cm == 0 || p.release_cm >= p.switch_cm))
    return "geodesic.release_cm must be 0 or >= geodesic.switch_cm";
  if (!(p.give_up_s >= 0) || !std::isfinite(p.give_up_s)) return "geodesic.give_up_s must be >= 0";
  if (!(p.give_up_radius_cm > 0) || !std::isfinite(p.give_up_radius_cm))
    return "geodesic.give_up_radius_cm must be > 0";
  if (!(p.ban_s > 0) || !std::isfinite(p.ban_s)) return "geodesic.ban_s must be > 0";
  return {};
}

void GeodesicField::set_map(const MapView& map, const std::vector<float>& charge, const GeodesicParams& p) {
  p_ = p;
  const int f = std::max(1, static_cast<int>(std::lround(p.block_cm / map.cell_size)));
  block_ = f * map.cell_size;
  rows_ = (map.rows + f - 1) / f;
  cols_ = (map.cols + f - 1) / f;
  origin_x_ = map.origin_x;
  origin_z_ = map.origin_z;
  const std::size_t n = static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_);
  q_.assign(n, 0.0f);
  std::vector<std::uint8_t> raw(n, 0);
  const int wall_level = static_cast<int>(std::ceil(p.obstacle_p * kOccupancyMax - 1e-9));
  for (int i = 0; i < map.rows; ++i) {
    const std::size_t bi = static_cast<std::size_t>(i / f) * static_cast<std::size_t>(cols_);
    const std::size_t row = static_cast<std::size_t>(i) * static_cast<std::size_t>(map.cols);
    for (int j = 0; j < map.cols; ++j) {
      const std::size_t b = bi + static_cast<std::size_t>(j / f);
      q_[b] += charge[row + static_cast<std::size_t>(j)];
      if (map.occupancy[row + static_cast<std::size_t>(j)] >= wall_level) raw[b] = 1;
    }
  }
  float top = 0.0f;
  if (p.min_fill > 0 || p.goal_force > 0)
    for (float c : charge) top = std::max(top, c);
  goal_ok_.assign(n, 0);
  if (p.goal_force > 0) {
    // Blocks with a wall cell are not goals: the inside of a wall stays unexplored for ever.
    const double need = std::max(1e-9, p.goal_min_charge * static_cast<double>(top) * f * f);
    for (std::size_t b = 0; b < n; ++b) goal_ok_[b] = !raw[b] && top > 0 && q_[b] >= need;
  }
  kept_.assign(n, 1);
  if (p.min_fill > 0) {
    // Box sums of the block charges over (2 r + 1)^2 blocks, through a summed-area table.
    const int r = p.fill_radius;
    std::vector<double> sat(static_cast<std::size_t>(rows_ + 1) * static_cast<std::size_t>(cols_ + 1), 0.0);
    auto at = [&](int i, int j) -> double& { return sat[static_cast<std::size_t>(i) * (cols_ + 1) + j]; };
    for (int i = 0; i < rows_; ++i)
      for (int j = 0; j < cols_; ++j)
        at(i + 1, j + 1) = q_[static_cast<std::size_t>(i) * cols_ + j] + at(i, j + 1) + at(i + 1, j) - at(i, j);
    for (int i = 0; i < rows_; ++i)
      for (int j = 0; j < cols_; ++j) {
        const int i0 = std::max(0, i - r), i1 = std::min(rows_, i + r + 1);
        const int j0 = std::max(0, j - r), j1 = std::min(cols_, j + r + 1);
        const double sum = at(i1, j1) - at(i0, j1) - at(i1, j0) + at(i0, j0);
        const double full = static_cast<double>(top) * f * f * (i1 - i0) * (j1 - j0);
        kept_[static_cast<std::size_t>(i) * cols_ + j] = full > 0 && sum >= p.min_fill * full;
      }
  }
  wall_ = raw;
  if (p.inflate > 0) {
    for (int i = 0; i < rows_; ++i)
      for (int j = 0; j < cols_; ++j) {
        if (!raw[static_cast<std::size_t>(i) * cols_ + j]) continue;
        for (int a = std::max(0, i - p.inflate); a <= std::min(rows_ - 1, i + p.inflate); ++a)
          for (int b = std::max(0, j - p.inflate); b <= std::min(cols_ - 1, j + p.inflate); ++b) {
            std::uint8_t& w = wall_[static_cast<std::size_t>(a) * cols_ + b];
            if (w == 0) w = 2;
          }
      }
  }
}

int GeodesicField::block_of(double x, double z) const {
  const int i = static_cast<int>(std::floor((x - origin_x_) / block_));
  const int j = static_cast<int>(std::floor((z - origin_z_) / block_));
  return std::clamp(i, 0, rows_ - 1) * cols_ + std::clamp(j, 0, cols_ - 1);
}

void GeodesicField::search(int start, std::vector<float>& dist, std::vector<int>* via) const {
  const std::size_t n = static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_);
  dist.assign(n, -1.0f);
  if (via) via->assign(n, -1);
  const int si = start / cols_, sj = start % cols_;
  const float look = static_cast<float>(p_.lookahead_cm / block_);
  // A robot pressed against a wall starts inside the grown band: it may leave through it.
  auto passable = [&](int b) {
    const std::uint8_t w = wall_[static_cast<std::size_t>(b)];
    if (w == 0 || b == start) return true;
    if (w == 1) return false;
    return std::max(std::abs(b / cols_ - si), std::abs(b % cols_ - sj)) <= p_.inflate;
  };
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  dist[static_cast<std::size_t>(start)] = 0.0f;
  if (via) (*via)[static_cast<std::size_t>(start)] = start;
  open.push({0.0f, start});
  static constexpr int kDi[8] = {-1, 1, 0, 0, -1, -1, 1, 1};
  static constexpr int kDj[8] = {0, 0, -1, 1, -1, 1, -1, 1};
  static constexpr float kLen[8] = {1, 1, 1, 1, 1.41421356f, 1.41421356f, 1.41421356f, 1.41421356f};
  while (!open.empty()) {
    const auto [d, u] = open.top();
    open.pop();
    if (d > dist[static_cast<std::size_t>(u)]) continue;
    if (!passable(u)) continue;  // reached (it pulls) but no path goes on through it
    const int ui = u / cols_, uj = u % cols_;
    for (int k = 0; k < 8; ++k) {
      const int vi = ui + kDi[k], vj = uj + kDj[k];
      if (vi < 0 || vj < 0 || vi >= rows_ || vj >= cols_) continue;
      if (k >= 4) {  // no corner cutting between two walls
        if (!passable(ui * cols_ + vj) && !passable(vi * cols_ + uj)) continue;
      }
      const int v = vi * cols_ + vj;
      const float nd = d + kLen[k];
      float& dv = dist[static_cast<std::size_t>(v)];
      if (dv >= 0.0f && nd >= dv) continue;
      dv = nd;
      if (via) (*via)[static_cast<std::size_t>(v)] = d < look ? v : (*via)[static_cast<std::size_t>(u)];
      open.push({nd, v});
    }
  }
}

Vec2 GeodesicField::pull(const Pose2& self, double k, const std::vector<Peer>& peers) const {
  if (!ready() || !std::isfinite(self.x) || !std::isfinite(self.z)) return {};
  thread_local std::vector<float> dist;
  thread_local std::vector<int> via;
  thread_local std::vector<float> nearest_peer, peer_dist;
  search(block_of(self.x, self.z), dist, &via);
  const bool split = p_.peer_share < 1.0 && !peers.empty();
  if (split) {
    nearest_peer.assign(dist.size(), -1.0f);
    for (const Peer& peer : peers) {
      if (!std::isfinite(peer.pose.x) || !std::isfinite(peer.pose.z)) continue;
      search(block_of(peer.pose.x, peer.pose.z), peer_dist, nullptr);
      for (std::size_t b = 0; b < dist.size(); ++b)
        if (peer_dist[b] >= 0.0f && (nearest_peer[b] < 0.0f || peer_dist[b] < nearest_peer[b]))
          nearest_peer[b] = peer_dist[b];
    }
  }
  double fx = 0, fz = 0;      // blocks that pass min_fill
  double ax_all = 0, az_all = 0;  // every block (used when none passes)
  bool any_kept = false;
  const double floor_cm = block_;
  for (std::size_t b = 0; b < q_.size(); ++b) {
    if (q_[b] <= 0.0f || dist[b] < 0.0f) continue;
    const int bi = static_cast<int>(b) / cols_, bj = static_cast<int>(b) % cols_;
    const double bx = origin_x_ + (bi + 0.5) * block_ - self.x;
    const double bz = origin_z_ + (bj + 0.5) * block_ - self.z;
    const double straight = std::hypot(bx, bz);
    const double path = static_cast<double>(dist[b]) * block_;
    double ax = bx, az = bz, d = straight;
    // An 8-connected path is at most 8.3 % longer than the straight line, plus the robot's
    // offset in its own block: within that the block is in plain view and pulls as in the
    // thesis; beyond it a wall is in the way and it pulls along its path's first leg.
    if (path > 1.09 * straight + block_) {
      const int a = via[b];
      ax = origin_x_ + (a / cols_ + 0.5) * block_ - self.x;
      az = origin_z_ + (a % cols_ + 0.5) * block_ - self.z;
      d = path;
    }
    const double len = std::hypot(ax, az);
    if (len <= 1e-9) continue;
    d = std::max(d, floor_cm);
    double w = q_[b] / std::pow(d, k) / len;
    if (split && nearest_peer[b] >= 0.0f && nearest_peer[b] < dist[b]) w *= p_.peer_share;
    if (kept_[b]) {
      fx += w * ax;
      fz += w * az;
      any_kept = true;
    }
    ax_all += w * ax;
    az_all += w * az;
  }
  if (!any_kept) return {ax_all, az_all};
  return {fx, fz};
}

bool GeodesicField::blocked(const Pose2& self, Vec2 dir, double length_cm) const {
  const double len = std::hypot(dir.x, dir.z);
  if (!ready() || !(len > 0) || !std::isfinite(len) || !std::isfinite(self.x) || !std::isfinite(self.z)) return false;
  const int own = block_of(self.x, self.z);
  const double step = 0.25 * block_;
  for (double s = step; s <= length_cm + 1e-9; s += step) {
    const int b = block_of(self.x + dir.x / len * s, self.z + dir.z / len * s);
    if (b != own && wall_[static_cast<std::size_t>(b)] == 1) return true;
  }
  return false;
}

FrontierGoal GeodesicField::goal(const Pose2& self, const std::vector<Peer>& peers,
                                 const std::vector<Vec2>& banned) const {
  FrontierGoal none;
  if (!ready() || p_.goal_force <= 0 || !std::isfinite(self.x) || !std::isfinite(self.z)) return none;
  thread_local std::vector<Pose2> robots;
  thread_local std::vector<std::vector<float>> dist, cost;
  thread_local std::vector<std::vector<int>> via;
  thread_local std::vector<std::uint8_t> taken;
  robots.assign(1, self);
  for (const Peer& peer : peers)
    if (std::isfinite(peer.pose.x) && std::isfinite(peer.pose.z)) robots.push_back(peer.pose);
  const std::size_t nr = robots.size(), n = q_.size();
  dist.resize(nr);
  via.resize(nr);
  cost.resize(nr);
  auto centre = [&](int b) {
    return Vec2{origin_x_ + (b / cols_ + 0.5) * block_, origin_z_ + (b % cols_ + 0.5) * block_};
  };
  bool any = false;
  for (std::size_t r = 0; r < nr; ++r) {
    const Pose2& at = robots[r];
    search(block_of(at.x, at.z), dist[r], &via[r]);
    cost[r].assign(n, -1.0f);
    const double phi = std::isfinite(at.heading) ? at.heading : 0.0;
    const double ban2 = p_.give_up_radius_cm * p_.give_up_radius_cm;
    for (std::size_t b = 0; b < n; ++b) {
      if (!goal_ok_[b] || dist[r][b] < 0.0f) continue;
      if (r == 0 && !banned.empty()) {
        const Vec2 c = centre(static_cast<int>(b));
        if (std::any_of(banned.begin(), banned.end(), [&](const Vec2& v) {
              return (c.x - v.x) * (c.x - v.x) + (c.z - v.z) * (c.z - v.z) <= ban2;
            }))
          continue;
      }
      const Vec2 w = centre(via[r][b]);
      double turn = std::atan2(w.z - at.z, w.x - at.x) - phi;
      turn = std::fabs(std::remainder(turn, 2.0 * M_PI));
      cost[r][b] = static_cast<float>(dist[r][b] * block_ + p_.goal_turn_cm * turn);
      any = true;
    }
  }
  if (!any) return none;
  // Total order over (robot, block) pairs: cost, then the robot's position, then the block, so
  // every robot picks the same pair whatever order its peers arrive in.
  auto before = [&](float c, std::size_t r, std::size_t b, float c2, std::size_t r2, std::size_t b2) {
    if (c != c2) return c < c2;
    if (robots[r].x != robots[r2].x) return robots[r].x < robots[r2].x;
    if (robots[r].z != robots[r2].z) return robots[r].z < robots[r2].z;
    return b < b2;
  };
  auto result = [&](std::size_t b) {
    FrontierGoal g;
    g.found = true;
    g.at = centre(static_cast<int>(b));
    g.waypoint = centre(via[0][b]);
    if (via[0][b] == static_cast<int>(b)) g.waypoint = g.at;
    g.cost = cost[0][b];
    return g;
  };
  taken.assign(n, 0);
  std::vector<std::uint8_t> assigned(nr, 0);
  const int spread = static_cast<int>(std::ceil(p_.goal_spread_cm / block_));
  const double spread2 = (p_.goal_spread_cm / block_) * (p_.goal_spread_cm / block_);
  for (std::size_t round = 0; round < nr; ++round) {
    float bc = 0.0f;
    std::size_t br = nr, bb = n;
    for (std::size_t r = 0; r < nr; ++r) {
      if (assigned[r]) continue;
      for (std::size_t b = 0; b < n; ++b) {
        const float c = cost[r][b];
        if (c < 0.0f || taken[b]) continue;
        if (br == nr || before(c, r, b, bc, br, bb)) bc = c, br = r, bb = b;
      }
    }
    if (br == nr) break;
    if (br == 0) return result(bb);
    assigned[br] = 1;
    const int gi = static_cast<int>(bb) / cols_, gj = static_cast<int>(bb) % cols_;
    for (int a = std::max(0, gi - spread); a <= std::min(rows_ - 1, gi + spread); ++a)
      for (int c = std::max(0, gj - spread); c <= std::min(cols_ - 1, gj + spread); ++c)
        if ((a - gi) * (a - gi) + (c - gj) * (c - gj) <= spread2) taken[static_cast<std::size_t>(a) * cols_ + c] = 1;
  }
  // More robots than goal areas: this one takes its own cheapest goal.
  std::size_t bb = n;
  for (std::size_t b = 0; b < n; ++b)
    if (cost[0][b] >= 0.0f && (bb == n || before(cost[0][b], 0, b, cost[0][bb], 0, bb))) bb = b;
  return bb == n ? none : result(bb);
}

std::vector<float> GeodesicField::distances(const Pose2& self) const {
  std::vector<float> dist;
  if (!ready()) return dist;
  search(block_of(self.x, self.z), dist, nullptr);
  for (float& d : dist)
    if (d >= 0.0f) d = static_cast<float>(d * block_);
  return dist;
}

}  // namespace agent_host::control
