// AVX2+FMA cell-sum kernel (built with -mavx2 -mfma, called only after a CPUID check).
// Far from the robot neither the clamp nor the |r|^2 floor can bind, so there the sum
// factors per row: sum_j clamp(s_j dx) = dx * sum_j s_j. Only the small box around the robot
// where they can bind runs the full clamped formula.
// Only intrinsics and compiler builtins here: an inline library function compiled in this
// file with AVX enabled could be the copy the linker keeps for every other file.
#include <immintrin.h>

#include "planner_kernel.hpp"

namespace agent_host::control::detail {

namespace {

// 32 occupancy levels with the dropped cells (level 255, or visited more than n times when
// gating) set to level 0, whose charge is 0. V > n  <=>  max(V, n + 1) == V on unsigned bytes.
inline __m256i gated_levels(const unsigned char* occ, const unsigned char* visits, bool gate,
                            __m256i b255, __m256i bn1) {
  const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(occ));
  __m256i drop = _mm256_cmpeq_epi8(b, b255);
  if (gate) {
    const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(visits));
    drop = _mm256_or_si256(drop, _mm256_cmpeq_epi8(_mm256_max_epu8(v, bn1), v));
  }
  return _mm256_andnot_si256(drop, b);
}

inline double hsum(__m256 v) {
  __m128 lo = _mm256_castps256_ps128(v);
  __m128 hi = _mm256_extractf128_ps(v, 1);
  lo = _mm_add_ps(lo, hi);
  lo = _mm_add_ps(lo, _mm_movehl_ps(lo, lo));
  lo = _mm_add_ss(lo, _mm_shuffle_ps(lo, lo, 1));
  return _mm_cvtss_f32(lo);
}

// 1/|r|^(K+1) from r2 and kr = r2 (K+1)/2. With y0 = rsqrt(r2) = (1 + eps)/|r|, the Newton
// step folded into the power, y0^(K+1) (1 + (K+1)/2 - kr y0^2), is accurate to O(eps^2) (about
// 1e-6 relative). It costs one multiply less than refining y0 first, and kr is formed with an
// add in the far loop: the multiply/FMA ports are this loop's bottleneck.
template <int K>
inline __m256 inv_pow(__m256 r2, __m256 kr, int k_runtime) {
  const __m256 y0 = _mm256_rsqrt_ps(r2);
  const __m256 y2 = _mm256_mul_ps(y0, y0);
  const float top = 1.0f + 0.5f * static_cast<float>((K < 0 ? k_runtime : K) + 1);
  const __m256 f = _mm256_fnmadd_ps(kr, y2, _mm256_set1_ps(top));
  if constexpr (K == 0) return _mm256_mul_ps(y0, f);
  if constexpr (K == 1) return _mm256_mul_ps(y2, f);
  if constexpr (K == 2) return _mm256_mul_ps(_mm256_mul_ps(y2, y0), f);
  if constexpr (K == 3) return _mm256_mul_ps(_mm256_mul_ps(y2, y2), f);
  if constexpr (K < 0) {  // any other integer exponent, chosen at run time
    __m256 p = y0;
    for (int i = 0; i < k_runtime; ++i) p = _mm256_mul_ps(p, y0);
    return _mm256_mul_ps(p, f);
  }
  return y0;
}

inline float inv_pow_scalar(float r2, int k) {
  const float y = 1.0f / __builtin_sqrtf(r2);
  float p = y;
  for (int e = 0; e < k; ++e) p *= y;
  return p;
}

// 8 charges at column j of a row: floats, or tent levels widened from bytes.
template <bool Bytes>
inline __m256 load_q(const float* q, const unsigned char* lv, int j) {
  if constexpr (Bytes)
    return _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(lv + j))));
  else
    return _mm256_loadu_ps(q + j);
}

template <int K, bool Bytes>
KernelSums run(const KernelInput& in) {
  const int k = in.exponent;
  const int cols8 = in.cols & ~7;
  const __m256 vscale = _mm256_set1_ps(in.scale);
  const __m256 vclamp = _mm256_set1_ps(in.clamp);
  const __m256 vnclamp = _mm256_set1_ps(-in.clamp);
  const __m256 vmin = _mm256_set1_ps(in.min_r2);
  double fx = 0.0, fz = 0.0;
  for (int i = 0; i < in.rows; ++i) {
    const float dxs = in.dx[i];
    const __m256 dx = _mm256_set1_ps(dxs);
    const __m256 dx2 = _mm256_set1_ps(dxs * dxs);
    const float kh = 0.5f * static_cast<float>((K < 0 ? k : K) + 1);
    const __m256 hdx2 = _mm256_set1_ps(kh * dxs * dxs);
    const __m256 vkh = _mm256_set1_ps(kh);
    const long row = static_cast<long>(i) * in.cols;
    const float* q = Bytes ? nullptr : in.charge + row;
    const unsigned char* lv = Bytes ? in.level + row : nullptr;
    const bool near_row = i >= in.near_r0 && i < in.near_r1;
    // near_c0/near_c1 are multiples of 8 (or cols8), see planner.cpp
    const int c0 = near_row ? in.near_c0 : cols8;
    const int c1 = near_row ? in.near_c1 : cols8;
    __m256 t0 = _mm256_setzero_ps(), t1 = _mm256_setzero_ps();  // far: sum q/|r|^(k+1)
    __m256 s0 = _mm256_setzero_ps(), s1 = _mm256_setzero_ps();  // far: sum q dz/|r|^(k+1)
    __m256 nx = _mm256_setzero_ps(), nz = _mm256_setzero_ps();  // near: clamped components
    auto far = [&](int j0, int j1) {
      int j = j0;
      for (; j + 16 <= j1; j += 16) {  // two independent chains hide the latency
        const __m256 dza = _mm256_loadu_ps(in.dz + j);
        const __m256 dzb = _mm256_loadu_ps(in.dz + j + 8);
        const __m256 r2a = _mm256_add_ps(dx2, _mm256_loadu_ps(in.dz2 + j));
        const __m256 r2b = _mm256_add_ps(dx2, _mm256_loadu_ps(in.dz2 + j + 8));
        const __m256 hra = _mm256_add_ps(hdx2, _mm256_loadu_ps(in.hdz2 + j));
        const __m256 hrb = _mm256_add_ps(hdx2, _mm256_loadu_ps(in.hdz2 + j + 8));
        const __m256 wa = _mm256_mul_ps(load_q<Bytes>(q, lv, j), inv_pow<K>(r2a, hra, k));
        const __m256 wb = _mm256_mul_ps(load_q<Bytes>(q, lv, j + 8), inv_pow<K>(r2b, hrb, k));
        t0 = _mm256_add_ps(t0, wa);
        t1 = _mm256_add_ps(t1, wb);
        s0 = _mm256_fmadd_ps(wa, dza, s0);
        s1 = _mm256_fmadd_ps(wb, dzb, s1);
      }
      for (; j < j1; j += 8) {
        const __m256 dza = _mm256_loadu_ps(in.dz + j);
        const __m256 r2a = _mm256_add_ps(dx2, _mm256_loadu_ps(in.dz2 + j));
        const __m256 hra = _mm256_add_ps(hdx2, _mm256_loadu_ps(in.hdz2 + j));
        const __m256 wa = _mm256_mul_ps(load_q<Bytes>(q, lv, j), inv_pow<K>(r2a, hra, k));
        t0 = _mm256_add_ps(t0, wa);
        s0 = _mm256_fmadd_ps(wa, dza, s0);
      }
    };
    far(0, c0);
    for (int j = c0; j < c1; j += 8) {
      const __m256 dz = _mm256_loadu_ps(in.dz + j);
      const __m256 r2 = _mm256_max_ps(_mm256_fmadd_ps(dz, dz, dx2), vmin);
      const __m256 s = _mm256_mul_ps(_mm256_mul_ps(vscale, load_q<Bytes>(q, lv, j)),
                                     inv_pow<K>(r2, _mm256_mul_ps(r2, vkh), k));
      nx = _mm256_add_ps(nx, _mm256_min_ps(_mm256_max_ps(_mm256_mul_ps(s, dx), vnclamp), vclamp));
      nz = _mm256_add_ps(nz, _mm256_min_ps(_mm256_max_ps(_mm256_mul_ps(s, dz), vnclamp), vclamp));
    }
    far(c1, cols8);
    double rx = hsum(nx), rz = hsum(nz);
    // The far sums carry neither scale nor dx yet.
    rx += static_cast<double>(in.scale) * dxs * hsum(_mm256_add_ps(t0, t1));
    rz += static_cast<double>(in.scale) * hsum(_mm256_add_ps(s0, s1));
    for (int j = cols8; j < in.cols; ++j) {  // ragged tail: exact scalar formula
      const float dzs = in.dz[j];
      const float r2 = __builtin_fmaxf(dxs * dxs + dzs * dzs, in.min_r2);
      const float qj = Bytes ? static_cast<float>(lv[j]) : q[j];
      const float s = in.scale * qj * inv_pow_scalar(r2, k);
      rx += __builtin_fminf(__builtin_fmaxf(s * dxs, -in.clamp), in.clamp);
      rz += __builtin_fminf(__builtin_fmaxf(s * dzs, -in.clamp), in.clamp);
    }
    fx += rx;
    fz += rz;
  }
  return {fx, fz};
}

}  // namespace

namespace {
// Charges of 8 quantised levels (already zeroed where dropped) in the low 8 bytes of `b`.
inline __m256 charge8(__m128i b, __m256 vc, __m256 v254, bool quadratic) {
  const __m256 q = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(b));
  const __m256 rest = _mm256_sub_ps(v254, q);
  return _mm256_mul_ps(vc, quadratic ? _mm256_mul_ps(q, rest) : _mm256_min_ps(q, rest));
}
}  // namespace

float charge_plane_avx2(const unsigned char* occ, const unsigned char* visits, int coverage,
                        bool quadratic, float c, long n, float* out) {
  const __m256 vc = _mm256_set1_ps(c);
  const __m256 v254 = _mm256_set1_ps(254.0f);
  const __m256i b255 = _mm256_set1_epi8(static_cast<char>(0xFF));
  // n >= 255 never gates (V saturates at 255).
  const bool gate = visits != nullptr && coverage < 255;
  const __m256i bn1 = _mm256_set1_epi8(static_cast<char>(gate ? coverage + 1 : 0));
  __m256 vmax = _mm256_setzero_ps();
  long k = 0;
  for (; k + 32 <= n; k += 32) {
    const __m256i b = gated_levels(occ + k, gate ? visits + k : nullptr, gate, b255, bn1);
    const __m128i lo = _mm256_castsi256_si128(b), hi = _mm256_extracti128_si256(b, 1);
    const __m256 c0 = charge8(lo, vc, v254, quadratic);
    const __m256 c1 = charge8(_mm_srli_si128(lo, 8), vc, v254, quadratic);
    const __m256 c2 = charge8(hi, vc, v254, quadratic);
    const __m256 c3 = charge8(_mm_srli_si128(hi, 8), vc, v254, quadratic);
    vmax = _mm256_max_ps(vmax, _mm256_max_ps(_mm256_max_ps(c0, c1), _mm256_max_ps(c2, c3)));
    _mm256_storeu_ps(out + k, c0);
    _mm256_storeu_ps(out + k + 8, c1);
    _mm256_storeu_ps(out + k + 16, c2);
    _mm256_storeu_ps(out + k + 24, c3);
  }
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, vmax);
  float m = 0.0f;
  for (float l : lanes) m = l > m ? l : m;
  for (; k < n; ++k) {
    const int q = occ[k];
    float v = q == 255 ? 0.0f : c * static_cast<float>(quadratic ? q * (254 - q) : (q < 254 - q ? q : 254 - q));
    if (visits != nullptr && visits[k] > coverage) v = 0.0f;
    out[k] = v;
    m = v > m ? v : m;
  }
  return m;
}

namespace {
template <bool Bytes>
KernelSums dispatch(const KernelInput& in) {
  switch (in.exponent) {
    case 0: return run<0, Bytes>(in);
    case 1: return run<1, Bytes>(in);
    case 2: return run<2, Bytes>(in);
    case 3: return run<3, Bytes>(in);
    default: return run<-1, Bytes>(in);
  }
}
}  // namespace

KernelSums cell_sum_avx2(const KernelInput& in) {
  return in.level != nullptr ? dispatch<true>(in) : dispatch<false>(in);
}

int tent_levels_avx2(const unsigned char* occ, const unsigned char* visits, int coverage, long n,
                     unsigned char* out) {
  const __m256i b255 = _mm256_set1_epi8(static_cast<char>(0xFF));
  const __m256i b254 = _mm256_set1_epi8(static_cast<char>(254));
  const bool gate = visits != nullptr && coverage < 255;
  const __m256i bn1 = _mm256_set1_epi8(static_cast<char>(gate ? coverage + 1 : 0));
  __m256i vmax = _mm256_setzero_si256();
  long k = 0;
  for (; k + 32 <= n; k += 32) {
    const __m256i b = gated_levels(occ + k, gate ? visits + k : nullptr, gate, b255, bn1);
    const __m256i t = _mm256_min_epu8(b, _mm256_subs_epu8(b254, b));
    vmax = _mm256_max_epu8(vmax, t);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + k), t);
  }
  alignas(32) unsigned char lanes[32];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), vmax);
  int m = 0;
  for (unsigned char l : lanes) m = l > m ? l : m;
  for (; k < n; ++k) {
    int q = occ[k];
    if (q == 255 || (visits != nullptr && visits[k] > coverage)) q = 0;
    const int t = q < 254 - q ? q : 254 - q;
    out[k] = static_cast<unsigned char>(t);
    m = t > m ? t : m;
  }
  return m;
}

}  // namespace agent_host::control::detail
