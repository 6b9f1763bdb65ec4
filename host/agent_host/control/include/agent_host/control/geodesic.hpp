// Geodesic cell term (beyond the thesis; on in the default configuration, off in "thesis"):
// the cell charges of eq. 4-9 pulled along the shortest path through the map instead of the
// straight line. The thesis's sum q_j r_j / |r_j|^(k+1) lets a charged region behind a wall
// pull the robot into the wall (a local minimum the avoidance reflex cannot leave); here each
// cell pulls towards the first leg of its shortest path around what the map knows to be
// occupied, with the path length as the distance:
//
//   F_cells = Q_i mu1 sum_j q_j u_j / max(d_j, s)^k
//
// d_j the 8-connected path length from the robot to coarse cell j (s cm on a side: the map is
// pooled into s x s blocks, charges summed), u_j the unit vector from the robot to the point
// where that path first gets `lookahead_cm` away (to the cell itself when nearer, and the
// straight line and distance when the path is no longer than a straight 8-connected one). Blocks
// holding a cell with p >= obstacle_p are walls; walls are grown by `inflate` blocks so a
// path keeps the robot's body clear of them. Grown and wall blocks still pull (their
// unexplored cells must be swept from outside) but no path runs through them. Blocks no path
// reaches (the inside of a box, a room behind a wall nobody has found a way around) do not
// pull. Without an obstacle in the map this is the thesis's term at block resolution.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "agent_host/control/map_view.hpp"
#include "agent_host/control/types.hpp"

namespace agent_host::control {

struct GeodesicParams {
  bool enabled = false;        // false: the thesis's straight-line sum
  double block_cm = 4.0;       // side of a pooled block, cm (rounded to whole map cells), > 0
  double obstacle_p = 0.6;     // a cell at or above this occupancy is a wall (coverage.occupied_above)
  int inflate = 1;             // blocks a wall grows by, 0..8
  double lookahead_cm = 12.0;  // where along the path the pull points, cm, >= 0
  // Share of its pull a block keeps when a peer is nearer to it (by path) than this robot:
  // 1 = every robot is pulled by every cell (the thesis's sum); below 1 the robots split the
  // unexplored area among them, each sweeping what it is nearest to (a Voronoi split).
  double peer_share = 1.0;     // 0..1
  // Scraps: a block whose neighbourhood (the blocks within fill_radius of it) holds less than
  // min_fill of the charge that neighbourhood had unexplored does not pull, while any block
  // that passes does. Slivers along walls and corners the footprint missed then no longer hold
  // a robot that has half swept a corridor; it heads for the large unexplored areas, and only
  // once none is left sweeps the scraps. 0 = every block pulls.
  double min_fill = 0.0;       // 0..1, a share of the largest cell charge in the map
  int fill_radius = 1;         // blocks, 0..8 (1: 3 x 3 blocks, 12 cm at 4 cm blocks)
  // Frontier goal with implicit task allocation (beyond the thesis; goal_force 0 = off): every
  // robot runs the same deterministic assignment from the shared map and the robots' poses. A
  // block is a goal when it holds at least goal_min_charge of a fully unexplored block's charge
  // and a path reaches it. Cost of a goal for a robot: its path length plus goal_turn_cm per
  // radian between the robot's heading and the path's first leg. Greedily, the cheapest
  // (robot, goal) pair over all robots is fixed, the goals within goal_spread_cm of it are
  // taken off, and so on; a robot left without a goal takes its own cheapest one. The pull
  // toward the robot's goal has magnitude goal_force (force units of eq. 4-9, like the peer
  // term 1e4 / r^2 at the defaults) and points along the path's first lookahead_cm; the summed
  // cell term is weighted by sum_weight (0: the goal alone).
  double goal_force = 0.0;       // >= 0
  double sum_weight = 1.0;       // >= 0
  double goal_min_charge = 0.5;  // 0..1
  double goal_turn_cm = 10.0;    // cm per radian, >= 0
  double goal_spread_cm = 40.0;  // cm, >= 0
  // > 0: the thesis's straight-line sum stays the cell term while the first switch_cm of its
  // direction crosses no block with a known wall; when one does, the terms above replace it.
  // 0: they always replace it.
  double switch_cm = 0.0;        // cm, >= 0
  // Hysteresis of that switch (0 and 0 = none: the choice is made afresh every step). Once a
  // wall has blocked the straight pull, the terms above stay for hold_s mission seconds after
  // the last step it blocked (HybridController keeps the time), and while they are on, a wall
  // within release_cm (instead of switch_cm) along the straight pull keeps them on.
  double hold_s = 0.0;           // s, >= 0
  double release_cm = 0.0;       // cm, 0 (= switch_cm) or >= switch_cm
  // Giving up a goal area (give_up_s 0 = never; HybridController keeps the state). A robot
  // whose frontier goal has stayed within give_up_radius_cm of one place for give_up_s mission
  // seconds of steps on the goal (a sliver by a wall or in a corner its reflexes keep it out
  // of) leaves every block within give_up_radius_cm of that place out of its own goals for
  // ban_s. Its peers' goals, in the allocation it computes, are unchanged.
  double give_up_s = 0.0;          // s, >= 0
  double give_up_radius_cm = 20.0; // cm, > 0
  double ban_s = 120.0;            // s, > 0
  // With sum_weight 0: when no goal is reachable on the known map (the object fill, taken for
  // walls, can close a passage), the cell term is the thesis's straight sum instead of nothing.
  bool no_goal_sum = false;
};

// A robot's frontier goal (GeodesicField::goal).
struct FrontierGoal {
  bool found = false;
  Vec2 at;         // centre of the goal block, arena frame
  Vec2 waypoint;   // where the path to it first gets lookahead_cm away (the goal when nearer)
  double cost = 0; // path length + turn cost, cm
};

std::string validate(const GeodesicParams& p);

// Pooled map and the path search; one per planner.
class GeodesicField {
 public:
  // Pools a map's charges (one value per map cell, row-major like the map) and walls.
  void set_map(const MapView& map, const std::vector<float>& charge, const GeodesicParams& p);
  bool ready() const { return rows_ > 0; }
  // The cell term (before Q_i mu1) at `self` with distance exponent k; zero when nothing
  // reachable has charge. Thread-compatible: scratch is per thread.
  // Peers (their poses) discount the blocks they are nearer to by params.peer_share.
  Vec2 pull(const Pose2& self, double k, const std::vector<Peer>& peers = {}) const;

  // This robot's goal under the implicit allocation among `self` and `peers` (geodesic.hpp);
  // found = false when no reachable block qualifies. Deterministic: robots that share a map
  // and the poses compute the same assignment.
  // `banned`: places whose blocks within give_up_radius_cm are not this robot's goals.
  FrontierGoal goal(const Pose2& self, const std::vector<Peer>& peers = {},
                    const std::vector<Vec2>& banned = {}) const;

  // True when the segment from `self` along `dir` for `length_cm` crosses a block holding a
  // known wall (the robot's own block left out).
  bool blocked(const Pose2& self, Vec2 dir, double length_cm) const;

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  // Shortest path length (cm) from `self` to every block, row-major; negative = unreached.
  std::vector<float> distances(const Pose2& self) const;

 private:
  void search(int start, std::vector<float>& dist, std::vector<int>* via) const;
  int block_of(double x, double z) const;

  GeodesicParams p_;
  int rows_ = 0, cols_ = 0;  // blocks
  double block_ = 0;         // block side, cm
  double origin_x_ = 0, origin_z_ = 0;
  std::vector<float> q_;             // summed charge per block
  std::vector<std::uint8_t> wall_;   // 1 wall, 2 grown around a wall
  std::vector<std::uint8_t> kept_;   // 1: the block's neighbourhood passes min_fill
  std::vector<std::uint8_t> goal_ok_;  // 1: the block holds goal_min_charge
};

}  // namespace agent_host::control
