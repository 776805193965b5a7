// The vector operations the project's width-generic kernels are written in,
// one struct per instruction set: Avx2Lanes (8 floats, __m256) and
// Avx512Lanes (16 floats, __m512). A kernel source included once per width
// (small_head_attention_pairs.inc) calls S::Load, S::Fmadd, ... on its
// struct S; each function carries its own target, so callers must be compiled
// for that target too (and run only on CPUs that have it: cpu_features.h).
// Element for element both compute the same: Exp2NonPositive is one
// algorithm (avx2_math.h); only the order of the horizontal reductions
// differs with the width.
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>

#include "model/functional/avx2_math.h"

// The target each struct's functions are compiled for; kernels written over
// a struct take the same (small_head_attention.cc).
#define WTMVS_TARGET_AVX2 __attribute__((target("avx2,fma")))
#define WTMVS_TARGET_AVX512 __attribute__((target("avx512f,fma")))

#define WTMVS_AVX2_LANES WTMVS_TARGET_AVX2 __attribute__((always_inline)) static inline
#define WTMVS_AVX512_LANES WTMVS_TARGET_AVX512 __attribute__((always_inline)) static inline

namespace wtmvs::model {

struct Avx2Lanes {
  using V = __m256;
  static constexpr int kLanes = 8;
  WTMVS_AVX2_LANES V Zero() { return _mm256_setzero_ps(); }
  WTMVS_AVX2_LANES V Set1(float x) { return _mm256_set1_ps(x); }
  WTMVS_AVX2_LANES V Broadcast(const float* p) { return _mm256_broadcast_ss(p); }
  WTMVS_AVX2_LANES V Load(const float* p) { return _mm256_loadu_ps(p); }
  WTMVS_AVX2_LANES void Store(float* p, V v) { _mm256_storeu_ps(p, v); }
  WTMVS_AVX2_LANES V Fmadd(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  WTMVS_AVX2_LANES V Add(V a, V b) { return _mm256_add_ps(a, b); }
  WTMVS_AVX2_LANES V Sub(V a, V b) { return _mm256_sub_ps(a, b); }
  WTMVS_AVX2_LANES V Mul(V a, V b) { return _mm256_mul_ps(a, b); }
  WTMVS_AVX2_LANES V Min(V a, V b) { return _mm256_min_ps(a, b); }
  WTMVS_AVX2_LANES V Max(V a, V b) { return _mm256_max_ps(a, b); }
  WTMVS_AVX2_LANES float Sum(V v) { return HorizontalSum(v); }
  WTMVS_AVX2_LANES float MaxOf(V v) { return HorizontalMax(v); }
  WTMVS_AVX2_LANES V Exp2(V y) { return Exp2NonPositive(y); }  // y <= 0
};

struct Avx512Lanes {
  using V = __m512;
  static constexpr int kLanes = 16;
  WTMVS_AVX512_LANES V Zero() { return _mm512_setzero_ps(); }
  WTMVS_AVX512_LANES V Set1(float x) { return _mm512_set1_ps(x); }
  WTMVS_AVX512_LANES V Broadcast(const float* p) { return _mm512_set1_ps(*p); }
  WTMVS_AVX512_LANES V Load(const float* p) { return _mm512_loadu_ps(p); }
  WTMVS_AVX512_LANES void Store(float* p, V v) { _mm512_storeu_ps(p, v); }
  WTMVS_AVX512_LANES V Fmadd(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  WTMVS_AVX512_LANES V Add(V a, V b) { return _mm512_add_ps(a, b); }
  WTMVS_AVX512_LANES V Sub(V a, V b) { return _mm512_sub_ps(a, b); }
  WTMVS_AVX512_LANES V Mul(V a, V b) { return _mm512_mul_ps(a, b); }
  WTMVS_AVX512_LANES V Min(V a, V b) { return _mm512_min_ps(a, b); }
  WTMVS_AVX512_LANES V Max(V a, V b) { return _mm512_max_ps(a, b); }
  // The two 256-bit halves combined, then reduced as Avx2Lanes does.
  WTMVS_AVX512_LANES float Sum(V v) { return HorizontalSum(_mm256_add_ps(Lower(v), Upper(v))); }
  WTMVS_AVX512_LANES float MaxOf(V v) { return HorizontalMax(_mm256_max_ps(Lower(v), Upper(v))); }
  WTMVS_AVX512_LANES __m256 Lower(V v) { return _mm512_castps512_ps256(v); }
  WTMVS_AVX512_LANES __m256 Upper(V v) { return _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1)); }
  // Exp2NonPositive (avx2_math.h) on 16 lanes, the same steps lane for lane.
  WTMVS_AVX512_LANES V Exp2(V y) {
    const __m512 lower = _mm512_set1_ps(-126.f);
    const __mmask16 kept = _mm512_cmp_ps_mask(y, lower, _CMP_NLT_UQ);  // not below -126
    y = _mm512_max_ps(y, lower);
    const __m512 n = _mm512_roundscale_ps(y, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    const __m512 f = _mm512_sub_ps(y, n);
    __m512 p = _mm512_set1_ps(kExp2Poly[0]);
    for (int i = 1; i < 6; ++i) p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(kExp2Poly[i]));
    const __m512i scaled = _mm512_add_epi32(_mm512_castps_si512(p), _mm512_slli_epi32(_mm512_cvtps_epi32(n), 23));
    return _mm512_maskz_mov_ps(kept, _mm512_castsi512_ps(scaled));
  }
};

}  // namespace wtmvs::model

#undef WTMVS_AVX2_LANES
#undef WTMVS_AVX512_LANES
#endif
