// Horizontal reductions of one AVX2 vector, for the project's kernels (call
// only from functions compiled for AVX2, on CPUs that have it).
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

}  // namespace wtmvs::model
#endif
