// Cell charge from occupancy (thesis Fig. 10, eq. 4-11): the charge curve and its lookup table
// over the bus's quantised occupancy levels (q = round(p * 254)).
#pragma once

#include <array>
#include <string>
#include <vector>

namespace agent_host::control {

enum class ChargeCurve {
  kTent = 0,       // Fig. 10 left (paper default): q_max * 2 min(p, 1 - p)
  kQuadratic = 1,  // Fig. 10 right, second order: q_max * 4 p (1 - p)
  kCustom = 2,     // any curve, given as a table of 255 charges (one per quantised level)
};

struct ChargeParams {
  ChargeCurve curve = ChargeCurve::kTent;
  // Peak cell charge, at p = 0.5, >= 0. The thesis's MATLAB MAX_CELL_CHARGE omits the factor 2
  // of the tent, so its swept "cell charge" c (0.01 .. 10, best 0.1 .. 0.5) is q_max = c / 2.
  double q_max = 0.25;
  // Visit gating (eq. 4-11): a cell visited more often than the coverage count n (V > n) has
  // no charge. Applied only when the map carries visit counts.
  bool visit_gating = true;
  // kCustom only: charge for q = 0..254, each finite and >= 0.
  std::vector<double> custom_table;
};

// Charge of one cell at occupancy probability p (clamped to [0, 1]); no visit gating.
double cell_charge(double p, const ChargeParams& params);

// Empty when usable, otherwise the problem (negative q_max, bad custom table...).
std::string validate(const ChargeParams& params);

// Charge for every quantised level 0..255; level 255 (invalid on the bus) has charge 0.
std::array<float, 256> charge_table(const ChargeParams& params);

}  // namespace agent_host::control
