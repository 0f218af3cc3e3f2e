#pragma once
/// @file
/// A minimal 8-wide float type for the pair loops, so that the kernels (kernels.h) and the pair
/// arithmetic are written once and evaluated either on scalars or on eight neighbours at once.
/// Only compiled where AVX2 and FMA are available (the solver's translation unit is built with
/// -march=native, see sim/CMakeLists.txt); everything has a scalar fallback.

#include <cmath>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#define SLUICE_SIM_HAVE_AVX2 1
#endif

namespace sluice::sim {

/// Branch-free choice used by the kernels: c ? a : b, also for SIMD masks.
template <class T>
inline T select(bool c, T a, T b) {
  return c ? a : b;
}

/// exp(x) for the kernels (Gaussian); the Float8 overload below is a polynomial.
inline double kernelExp(double x) {
  return std::exp(x);
}
inline float kernelExp(float x) {
  return std::exp(x);
}

#if defined(SLUICE_SIM_HAVE_AVX2)
struct Mask8 {
  __m256 m;
};

struct Float8 {
  __m256 v;
  Float8() = default;
  Float8(__m256 x) : v(x) {}  // NOLINT: implicit on purpose, for intrinsics
  explicit Float8(float x) : v(_mm256_set1_ps(x)) {}
  explicit Float8(double x) : v(_mm256_set1_ps(static_cast<float>(x))) {}
  explicit Float8(int x) : v(_mm256_set1_ps(static_cast<float>(x))) {}
  float sum() const {
    const __m128 lo = _mm256_castps256_ps128(v), hi = _mm256_extractf128_ps(v, 1);
    __m128 s = _mm_add_ps(lo, hi);
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
    return _mm_cvtss_f32(s);
  }
  float max() const {
    const __m128 lo = _mm256_castps256_ps128(v), hi = _mm256_extractf128_ps(v, 1);
    __m128 s = _mm_max_ps(lo, hi);
    s = _mm_max_ps(s, _mm_movehl_ps(s, s));
    s = _mm_max_ss(s, _mm_shuffle_ps(s, s, 1));
    return _mm_cvtss_f32(s);
  }
};

inline Float8 operator+(Float8 a, Float8 b) {
  return _mm256_add_ps(a.v, b.v);
}
inline Float8 operator-(Float8 a, Float8 b) {
  return _mm256_sub_ps(a.v, b.v);
}
inline Float8 operator*(Float8 a, Float8 b) {
  return _mm256_mul_ps(a.v, b.v);
}
inline Float8 operator/(Float8 a, Float8 b) {
  return _mm256_div_ps(a.v, b.v);
}
inline Float8 operator-(Float8 a) {
  return _mm256_xor_ps(a.v, _mm256_set1_ps(-0.0f));
}
inline Mask8 operator<(Float8 a, Float8 b) {
  return {_mm256_cmp_ps(a.v, b.v, _CMP_LT_OQ)};
}
inline Float8 select(Mask8 c, Float8 a, Float8 b) {
  return _mm256_blendv_ps(b.v, a.v, c.m);
}
inline Float8 sqrt(Float8 a) {
  return _mm256_sqrt_ps(a.v);
}
inline Float8 min(Float8 a, Float8 b) {
  return _mm256_min_ps(a.v, b.v);
}
inline Float8 max(Float8 a, Float8 b) {
  return _mm256_max_ps(a.v, b.v);
}
inline Float8 abs(Float8 a) {
  return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), a.v);
}

/// exp(x) on eight floats, for x in [-87, 87]: x = n ln2 + r, |r| <= ln2 / 2, 2^n from the
/// exponent bits and e^r from the degree-7 Taylor-like minimax polynomial of Cephes (relative
/// error about 2e-7, i.e. float rounding).
inline Float8 kernelExp(Float8 x) {
  __m256 v = _mm256_min_ps(_mm256_max_ps(x.v, _mm256_set1_ps(-87.0f)), _mm256_set1_ps(87.0f));
  const __m256 fx = _mm256_round_ps(_mm256_mul_ps(v, _mm256_set1_ps(1.44269504088896341f)),
                                    _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  // Two-part ln2 so that r keeps full float precision.
  v = _mm256_fnmadd_ps(fx, _mm256_set1_ps(0.693359375f), v);
  v = _mm256_fnmadd_ps(fx, _mm256_set1_ps(-2.12194440e-4f), v);
  __m256 y = _mm256_set1_ps(1.9875691500e-4f);
  y = _mm256_fmadd_ps(y, v, _mm256_set1_ps(1.3981999507e-3f));
  y = _mm256_fmadd_ps(y, v, _mm256_set1_ps(8.3334519073e-3f));
  y = _mm256_fmadd_ps(y, v, _mm256_set1_ps(4.1665795894e-2f));
  y = _mm256_fmadd_ps(y, v, _mm256_set1_ps(1.6666665459e-1f));
  y = _mm256_fmadd_ps(y, v, _mm256_set1_ps(5.0000001201e-1f));
  y = _mm256_fmadd_ps(y, _mm256_mul_ps(v, v), _mm256_add_ps(v, _mm256_set1_ps(1.0f)));
  const __m256i e =
      _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(fx), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(y, _mm256_castsi256_ps(e));
}

/// In-place transpose of an 8x8 float block: r[k] holds record k on entry, field k on return.
inline void transpose8(__m256 r[8]) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 s0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s4 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s5 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s6 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s7 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(3, 2, 3, 2));
  r[0] = _mm256_permute2f128_ps(s0, s4, 0x20);
  r[1] = _mm256_permute2f128_ps(s1, s5, 0x20);
  r[2] = _mm256_permute2f128_ps(s2, s6, 0x20);
  r[3] = _mm256_permute2f128_ps(s3, s7, 0x20);
  r[4] = _mm256_permute2f128_ps(s0, s4, 0x31);
  r[5] = _mm256_permute2f128_ps(s1, s5, 0x31);
  r[6] = _mm256_permute2f128_ps(s2, s6, 0x31);
  r[7] = _mm256_permute2f128_ps(s3, s7, 0x31);
}
#endif

}  // namespace sluice::sim
