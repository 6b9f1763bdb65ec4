// Charge curves of thesis Fig. 10 and their quantised lookup table.
#include "agent_host/control/charge.hpp"

#include <algorithm>
#include <cmath>

#include "agent_host/control/map_view.hpp"

namespace agent_host::control {

double cell_charge(double p, const ChargeParams& params) {
  if (!std::isfinite(p)) return 0.0;
  p = std::clamp(p, 0.0, 1.0);
  switch (params.curve) {
    case ChargeCurve::kTent:
      return params.q_max * 2.0 * std::min(p, 1.0 - p);
    case ChargeCurve::kQuadratic:
      return params.q_max * 4.0 * p * (1.0 - p);
    case ChargeCurve::kCustom: {
      if (params.custom_table.size() != kOccupancyMax + 1u) return 0.0;
      const auto q = static_cast<std::size_t>(std::lround(p * kOccupancyMax));
      return params.custom_table[q];
    }
  }
  return 0.0;
}

std::string validate(const ChargeParams& params) {
  if (!std::isfinite(params.q_max) || params.q_max < 0) return "q_max must be finite and >= 0";
  if (params.curve == ChargeCurve::kCustom) {
    if (params.custom_table.size() != kOccupancyMax + 1u)
      return "custom charge table must have 255 entries (one per occupancy level 0..254)";
    for (double v : params.custom_table)
      if (!std::isfinite(v) || v < 0) return "custom charge table entries must be finite and >= 0";
  }
  return {};
}

std::array<float, 256> charge_table(const ChargeParams& params) {
  std::array<float, 256> t{};
  // The built-in curves are evaluated in float as c * (integer) so the planner's vectorised
  // charge plane (planner_kernel_avx2.cpp) reproduces this table bit for bit.
  const float tent_c = static_cast<float>(params.q_max * 2.0 / kOccupancyMax);
  const float quad_c = static_cast<float>(params.q_max * 4.0 / (double(kOccupancyMax) * kOccupancyMax));
  for (int q = 0; q <= kOccupancyMax; ++q) {
    float v = 0.0f;
    switch (params.curve) {
      case ChargeCurve::kTent: v = tent_c * static_cast<float>(std::min(q, kOccupancyMax - q)); break;
      case ChargeCurve::kQuadratic: v = quad_c * static_cast<float>(q * (kOccupancyMax - q)); break;
      case ChargeCurve::kCustom: v = static_cast<float>(cell_charge(q / double(kOccupancyMax), params)); break;
    }
    t[static_cast<std::size_t>(q)] = v;
  }
  t[255] = 0.0f;
  return t;
}

}  // namespace agent_host::control
