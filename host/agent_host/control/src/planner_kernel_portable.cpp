// Portable cell-sum kernel: the exact per-cell formula (floor, clamp) in float for every cell,
// summed per row in float and across rows in double. Reference for the AVX2 kernel.
#include <algorithm>
#include <cmath>

#include "planner_kernel.hpp"

namespace agent_host::control::detail {

namespace {
// r2^-(k+1)/2, i.e. 1/|r|^(k+1): the component factor for an |F| ~ 1/|r|^k law.
inline float inv_pow(float r2, int k, double k_real) {
  if (k < 0) return static_cast<float>(std::pow(static_cast<double>(r2), -0.5 * (k_real + 1.0)));
  const float y = 1.0f / std::sqrt(r2);
  float p = y;
  for (int e = 0; e < k; ++e) p *= y;
  return p;
}

template <bool Bytes>
KernelSums sum(const KernelInput& in) {
  KernelSums out;
  const float c = in.clamp;
  for (int i = 0; i < in.rows; ++i) {
    const float dx = in.dx[i];
    const float dx2 = dx * dx;
    const long row = static_cast<long>(i) * in.cols;
    float sx = 0.0f, sz = 0.0f;
    for (int j = 0; j < in.cols; ++j) {
      const float dz = in.dz[j];
      const float r2 = std::max(dx2 + dz * dz, in.min_r2);
      const float q = Bytes ? static_cast<float>(in.level[row + j]) : in.charge[row + j];
      const float s = in.scale * q * inv_pow(r2, in.exponent, in.exponent_real);
      sx += std::clamp(s * dx, -c, c);
      sz += std::clamp(s * dz, -c, c);
    }
    out.fx += sx;
    out.fz += sz;
  }
  return out;
}

}  // namespace

KernelSums cell_sum_portable(const KernelInput& in) {
  return in.level != nullptr ? sum<true>(in) : sum<false>(in);
}

}  // namespace agent_host::control::detail
