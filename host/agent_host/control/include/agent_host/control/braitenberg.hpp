// Braitenberg obstacle avoidance (eq. 2-11, Table 1) and the proximity hit cells it reports
// (eq. 2-9, 2-10). Defaults are the thesis's MATLAB controller (Appendix C).
#pragma once

#include <array>
#include <vector>

#include "agent_host/control/map_view.hpp"
#include "agent_host/control/types.hpp"

namespace agent_host::control {

// Which sensors feed the weighted sum. The thesis's code adds only the sensors above their
// threshold (its text says all eight are used unthresholded): the code is the default.
enum class BraitenbergInputs { kOverThreshold = 0, kAll = 1 };

struct BraitenbergParams {
  // Table 1: row 0 left wheel, row 1 right wheel; column k = sensor ps_k (thesis "Prox k+1").
  std::array<std::array<double, kNumIr>, 2> weights{{{-1, -1, -0.05, 0.5, -0.5, 0.5, 1, 1},
                                                     {1, 1, 0.5, -0.5, 0.5, -0.5, -1, -1}}};
  WheelSpeeds base{200, 200};   // steps/s before the weighted sum
  int clamp_min = -200;         // steps/s, applied to each wheel after the sum
  int clamp_max = 200;
  // Per-sensor obstacle thresholds (IR counts; a reading strictly above triggers). The thesis
  // does not print its values: 235 is the Webots calibration reading at 3 cm from the sensor.
  std::array<int, kNumIr> thresholds{235, 235, 235, 235, 235, 235, 235, 235};
  // Hit distance beta (cm from the robot centre) per sensor; default = sensor radius plus the
  // calibrated distance at the default threshold (3.5 + 3.0).
  std::array<double, kNumIr> beta_cm{6.5, 6.5, 6.5, 6.5, 6.5, 6.5, 6.5, 6.5};
  BraitenbergInputs inputs = BraitenbergInputs::kOverThreshold;
};

// Bit k set when sensor k reads above its threshold (scaled by `ratio`, for hysteresis).
unsigned obstacle_mask(const IrReadings& ir, const BraitenbergParams& p, double ratio = 1.0);

// Wheel speeds from the Braitenberg sum. Each term prox*weight is rounded to an integer before
// it is added, as the thesis's int16() conversion does; the result is clamped to
// [clamp_min, clamp_max] and never leaves +-1000. `ratio` scales the thresholds that select
// the contributing sensors (hysteresis while already avoiding; 1 = the thresholds as given).
WheelSpeeds braitenberg_speeds(const IrReadings& ir, const BraitenbergParams& p, double ratio = 1.0);

// Braitenberg speeds with head-on handling: Table 1 is left/right symmetric, so an obstacle
// straight ahead (a wall met head-on, a corner) cancels in the sum and the result is straight on.
// When turn_speed > 0 and a front sensor (ps0 or ps7) triggers while the wheels differ by less
// than min_diff, the robot instead turns on the spot at turn_speed away from the side with the
// larger readings. turn_speed 0: braitenberg_speeds() as is (the thesis).
WheelSpeeds avoidance_speeds(const IrReadings& ir, const BraitenbergParams& p, double ratio, int turn_speed,
                             int min_diff);

// A proximity hit: the cell at the end of sensor `sensor`'s ray of length beta.
struct ProximityHit {
  int sensor = 0;   // 0..7
  int row = 0;      // cell (row along x, column along z)
  int col = 0;
  double x = 0.0;   // cm, the cell's centre (what the bus observation carries)
  double z = 0.0;
};

// One hit per sensor set in `mask` whose ray end falls inside the map; rays ending outside are
// dropped, as the thesis's code drops them.
std::vector<ProximityHit> proximity_hits(const Pose2& pose, unsigned mask,
                                         const BraitenbergParams& p, const MapView& grid);

}  // namespace agent_host::control
