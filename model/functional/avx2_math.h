// AVX2 building blocks of the project's kernels: horizontal reductions of
// one vector, 2^y for y <= 0, erf (call only from functions compiled for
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

// log2(e): e^x = 2^(x log2 e). Callers of Exp2NonPositive fold it into
// their scale (the attention's scores, the Gaussian's -1/2).
constexpr float kLog2e = 1.44269504088896341f;

// 2^f for |f| <= 1/2: the degree-5 minimax polynomial's coefficients,
// highest power first (Horner's rule; shared by every width's Exp2NonPositive).
constexpr float kExp2Poly[6] = {1.327647013e-03f, 9.675540961e-03f, 5.550713092e-02f,
                                2.402212024e-01f, 6.931469440e-01f, 1.000000119e+00f};

// 2^y for y <= 0 (e^x as 2^(x log2 e): attention scores minus their
// maximum, -x^2 / 2): y = n + f, n = round(y), |f| <= 1/2 (f exact), 2^f
// by its degree-5 minimax polynomial (relative error <= 2.2e-7, as the
// degree-6 Taylor polynomial of e^r after a two-part ln 2 reduction had
// been, with five multiply-adds and no multiply for eight and two), n added
// to the exponent bits; below -126 (2^y < 1.2e-38) 0.
__attribute__((target("avx2,fma"), always_inline)) inline __m256 Exp2NonPositive(__m256 y) {
  const __m256 lower = _mm256_set1_ps(-126.f);
  const __m256 tiny = _mm256_cmp_ps(y, lower, _CMP_LT_OQ);
  y = _mm256_max_ps(y, lower);
  const __m256 n = _mm256_round_ps(y, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  const __m256 f = _mm256_sub_ps(y, n);
  __m256 p = _mm256_set1_ps(kExp2Poly[0]);
  for (int i = 1; i < 6; ++i) p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(kExp2Poly[i]));
  // p in [0.70, 1.42] and n >= -126: the exponent field stays >= 0.
  const __m256i scaled = _mm256_add_epi32(_mm256_castps_si256(p), _mm256_slli_epi32(_mm256_cvtps_epi32(n), 23));
  return _mm256_andnot_ps(tiny, _mm256_castsi256_ps(scaled));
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
