// Internal interface of the planner's cell-sum kernels (portable and AVX2+FMA builds).
#pragma once

namespace agent_host::control::detail {

struct KernelInput {
  const float* charge = nullptr;  // rows*cols, row-major; or null when `level` is given
  const unsigned char* level = nullptr;  // rows*cols tent levels 0..127 (charge = level * c)
  int rows = 0;
  int cols = 0;
  const float* dx = nullptr;      // rows: cell centre x minus robot x, cm
  const float* dz = nullptr;      // cols: cell centre z minus robot z, cm
  const float* dz2 = nullptr;     // cols: dz^2 (AVX2 kernel)
  const float* hdz2 = nullptr;    // cols: dz^2 (k+1)/2 (AVX2 kernel)
  float scale = 1.0f;             // Q_i * mu1 (times c when `level` is used)
  float clamp = 0.0f;             // per-component clamp; +inf when disabled
  float min_r2 = 1.0f;            // floor of |r|^2
  int exponent = 2;               // integer k (the AVX2 kernel needs one), or -1
  double exponent_real = 2.0;     // k as given
  // Cells outside rows [near_r0, near_r1) x cols [near_c0, near_c1) are far enough that
  // neither the clamp nor the floor can bind; the kernel may skip both there.
  int near_r0 = 0, near_r1 = 0, near_c0 = 0, near_c1 = 0;
};

struct KernelSums {
  double fx = 0.0;
  double fz = 0.0;
};

KernelSums cell_sum_portable(const KernelInput& in);
#if defined(AGENT_CONTROL_HAVE_AVX2_KERNEL)
KernelSums cell_sum_avx2(const KernelInput& in);

// Charge plane for the built-in curves: c * min(q, 254 - q) (tent, quadratic = false) or
// c * q (254 - q) (quadratic), level 255 -> 0, and 0 where visits[k] > coverage (visits may be
// null). Returns the largest charge.
float charge_plane_avx2(const unsigned char* occ, const unsigned char* visits, int coverage,
                        bool quadratic, float c, long n, float* out);

// Tent levels min(q, 254 - q) as bytes, 0 for level 255 and where visits[k] > coverage.
// Returns the largest level.
int tent_levels_avx2(const unsigned char* occ, const unsigned char* visits, int coverage, long n,
                     unsigned char* out);
#endif

}  // namespace agent_host::control::detail
