// AVX2 building blocks of the project's kernels: horizontal reductions of
// one vector, e^x for x <= 0, erf (call only from functions compiled for
// AVX2 and FMA, on CPUs that have them: CpuHasAvx2Fma).
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>

namespace wtmvs::model {

// The sum of v's 8 lanes: pairs of halves, then of quarters, then the last two.
__attribute__((target("avx2"), always_inline)) inline float HorizontalSum(__m256 v) {
  const __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(t, _mm_movehdup_ps(t)));
}

// The maximum of v's 8 lanes, in the same order.
__attribute__((target("avx2"), always_inline)) inline float HorizontalMax(__m256 v) {
  const __m128 s = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_max_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_max_ss(t, _mm_movehdup_ps(t)));
}

// e^x for x <= 0 (attention scores minus their maximum, -x^2 / 2):
// x = n ln 2 + r, |r| <= ln 2 / 2, e^r by its degree-6 Taylor polynomial,
// 2^n through the exponent bits; below -87 (e^x < 1.7e-38) 0.
__attribute__((target("avx2,fma"), always_inline)) inline __m256 ExpNonPositive(__m256 x) {
  const __m256 lower = _mm256_set1_ps(-87.f);
  const __m256 tiny = _mm256_cmp_ps(x, lower, _CMP_LT_OQ);
  x = _mm256_max_ps(x, lower);
  const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  // r = x - n ln 2, ln 2 in two parts (Cody-Waite) so that r stays exact.
  __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);
  r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
  __m256 p = _mm256_set1_ps(1.f / 720);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f / 120));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f / 24));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f / 6));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(0.5f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f));
  const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_andnot_ps(tiny, _mm256_mul_ps(p, _mm256_castsi256_ps(bits)));
}

// erf(x) by Abramowitz and Stegun 7.1.26 (|error| <= 1.5e-7): with
// t = 1 / (1 + 0.3275911 |x|), erf|x| = 1 - t (a1 + t (a2 + ... a5)) e^(-x^2),
// the sign of x put back. e2 = e^(-x^2), which callers may share.
__attribute__((target("avx2,fma"), always_inline)) inline __m256 ErfWithExp(__m256 x, __m256 e2) {
  const __m256 sign = _mm256_and_ps(x, _mm256_set1_ps(-0.f));
  const __m256 ax = _mm256_andnot_ps(_mm256_set1_ps(-0.f), x);
  const __m256 t = _mm256_div_ps(_mm256_set1_ps(1.f), _mm256_fmadd_ps(_mm256_set1_ps(0.3275911f), ax, _mm256_set1_ps(1.f)));
  __m256 p = _mm256_set1_ps(1.061405429f);
  p = _mm256_fmadd_ps(p, t, _mm256_set1_ps(-1.453152027f));
  p = _mm256_fmadd_ps(p, t, _mm256_set1_ps(1.421413741f));
  p = _mm256_fmadd_ps(p, t, _mm256_set1_ps(-0.284496736f));
  p = _mm256_fmadd_ps(p, t, _mm256_set1_ps(0.254829592f));
  const __m256 y = _mm256_fnmadd_ps(_mm256_mul_ps(p, t), e2, _mm256_set1_ps(1.f));
  return _mm256_or_ps(y, sign);
}

}  // namespace wtmvs::model
#endif
