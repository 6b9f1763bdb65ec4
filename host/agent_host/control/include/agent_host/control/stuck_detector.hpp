// Lack-of-progress detection for one robot over sliding windows of mission time. The hybrid
// controller starts an escape (escape.hpp) when any criterion fires:
//  (a) too few cells newly covered by the robot's own footprint (cells it has never been over),
//  (b) too small a net displacement,
//  (c) avoidance most of the time while staying within a small radius.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "agent_host/control/map_view.hpp"
#include "agent_host/control/types.hpp"

namespace agent_host::control {

// Trigger bits (also in the escape event's reason text).
enum StuckTrigger : unsigned {
  kStuckNoNewCells = 1,        // (a)
  kStuckNoDisplacement = 2,    // (b)
  kStuckRepeatedAvoidance = 4, // (c)
};
std::string stuck_trigger_names(unsigned bits);  // "no_new_cells+no_displacement"

// Defaults are chosen from the robot's speed (200 steps/s = 2.58 cm/s): in a window the robot
// would cover (window * 2.58 cm) x 13 cm of fresh cells when it makes progress, and a 0 turns
// a criterion off. See control/README.md for the reasoning and the measurements.
struct StuckParams {
  bool enabled = true;
  // (a) 60 s: ~155 cm of travel, longer than any honest trip back over the robot's own trail in
  // the 120 x 240 cm arena; 150 cells is under 12 cm of fresh travel with the 13-cell footprint.
  double window_s = 60.0;
  int min_new_cells = 150;
  int footprint_half_cells = 6;      // own footprint (2h+1)^2 cells, the map's free-space square
  // (b) 15 s: ~39 cm of travel; a robot pinned on a wall or turning in place moves less than 5 cm.
  double displacement_window_s = 15.0;
  double min_displacement_cm = 5.0;
  // (c) 20 s in avoidance more than half the time within 15 cm: the planner/avoidance
  // oscillation at a wall the thesis reports (4.3), which (a) would also catch, later.
  double avoid_window_s = 20.0;
  double max_avoid_fraction = 0.5;   // (0, 1]
  double avoid_radius_cm = 15.0;
};

std::string validate(const StuckParams& p);

class StuckDetector {
 public:
  // Forgets the history; `grid` gives the geometry of the own-footprint cells.
  void configure(const StuckParams& params, const MapView& grid);
  void reset();  // forget the history (after an escape, a safety stop, a new run)

  // Records one control step at mission time t (s); returns StuckTrigger bits, 0 when the robot
  // makes progress or the history is shorter than a window.
  unsigned update(double t, const Pose2& pose, bool avoiding);

  std::int64_t own_cells() const { return cells_; }  // cells ever covered by the footprint
  // Figures of the last update, for the event text: new cells in window (a), displacement (b),
  // avoidance fraction (c).
  std::int64_t last_new_cells() const { return last_new_cells_; }
  double last_displacement_cm() const { return last_disp_; }
  double last_avoid_fraction() const { return last_avoid_; }

 private:
  struct Sample {
    double t, x, z;
    std::int64_t cells;  // own cells covered up to this sample
    std::int64_t avoid;  // avoiding steps up to this sample
  };
  const Sample* at_or_before(double t) const;

  StuckParams p_;
  int rows_ = 0, cols_ = 0;
  double cell_ = 1.0, ox_ = 0.0, oz_ = 0.0;
  std::vector<std::uint8_t> covered_;
  std::deque<Sample> hist_;
  std::int64_t cells_ = 0, avoid_ = 0;
  std::int64_t last_new_cells_ = 0;
  double last_disp_ = 0.0, last_avoid_ = 0.0;
};

}  // namespace agent_host::control
