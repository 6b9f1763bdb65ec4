// Non-owning view of the occupancy map planes as the bus carries them (protocol/bus.md, kind M).
// Row i runs along x, column j along z; index i*cols + j; cell (i, j) centre is
// (origin_x + (i + 0.5) cell_size, origin_z + (j + 0.5) cell_size) cm.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace agent_host::control {

inline constexpr std::uint8_t kOccupancyMax = 254;      // q = round(p * 254): 254 = occupied
inline constexpr std::uint8_t kOccupancyUnknown = 127;  // p = 0.5 (the initial value)

struct MapView {
  int rows = 0;               // cells along x, 1..2048
  int cols = 0;               // cells along z, 1..2048 (rows*cols <= 4,194,304)
  double cell_size = 1.0;     // cm, > 0
  double origin_x = 0.0;      // cm, arena x of the corner of cell (0, 0)
  double origin_z = 0.0;      // cm
  const std::uint8_t* occupancy = nullptr;  // rows*cols quantised p: 0..254 (p = q / 254)
  const std::uint8_t* visits = nullptr;     // optional rows*cols visit counts (saturate at 255)
  int coverage_count = 0;     // n of eq. 4-11, >= 0
  std::uint32_t revision = 0; // map seq, for the caller's bookkeeping

  std::size_t cells() const { return static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols); }
  // Centre of cell (i, j), cm.
  double centre_x(int i) const { return origin_x + (i + 0.5) * cell_size; }
  double centre_z(int j) const { return origin_z + (j + 0.5) * cell_size; }
  // Cell containing (x, z); false when the point is outside the mapped area.
  bool cell_of(double x, double z, int& i, int& j) const;
  // Empty string when the view is usable, otherwise what is wrong with it.
  std::string validate() const;
};

inline constexpr int kMaxMapSide = 2048;
inline constexpr std::size_t kMaxMapCells = 4194304;

}  // namespace agent_host::control
