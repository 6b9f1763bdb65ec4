// Occupancy map view: cell lookup and validation of the sizes the bus allows.
#include "agent_host/control/map_view.hpp"

#include <cmath>

namespace agent_host::control {

bool MapView::cell_of(double x, double z, int& i, int& j) const {
  if (!(cell_size > 0) || !std::isfinite(x) || !std::isfinite(z)) return false;
  const double fi = std::floor((x - origin_x) / cell_size);
  const double fj = std::floor((z - origin_z) / cell_size);
  if (fi < 0 || fj < 0 || fi >= rows || fj >= cols) return false;
  i = static_cast<int>(fi);
  j = static_cast<int>(fj);
  return true;
}

std::string MapView::validate() const {
  if (rows <= 0 || cols <= 0) return "map has no cells";
  if (rows > kMaxMapSide || cols > kMaxMapSide || cells() > kMaxMapCells)
    return "map larger than 2048 x 2048 cells";
  if (!(cell_size > 0) || !std::isfinite(cell_size)) return "cell_size must be > 0";
  if (!std::isfinite(origin_x) || !std::isfinite(origin_z)) return "origin must be finite";
  if (occupancy == nullptr) return "occupancy plane missing";
  if (coverage_count < 0) return "coverage_count must be >= 0";
  return {};
}

}  // namespace agent_host::control
