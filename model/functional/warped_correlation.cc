#include "model/functional/warped_correlation.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <tuple>
#include <utility>
#include <vector>

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include "model/functional/avx2_math.h"
#include "model/functional/cpu_features.h"
#include "model/functional/parallel_chunks.h"
#include "model/functional/warping.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace wtmvs::model {

namespace {

std::atomic<bool> g_fused{true};
std::atomic<bool> g_fused_aggregation{true};
std::atomic<bool> g_simd{true};

// The projection of ProjectPixels for one batch item: reference pixel
// (x, y) at depth z -> source (X, Y, Z) = (rot * (x, y, 1)) * z + trans.
struct Projection {
  float r[9], t[3];
};

// Reference pixel (x, y) at depth z to the source pixel (*u, *v); returns
// the source camera's Z (the point is in front of it where Z > 1e-6).
inline __attribute__((always_inline)) float ProjectToSource(const Projection& P, float x, float y, float z, float* u,
                                                            float* v) {
  const float X = (P.r[0] * x + P.r[1] * y + P.r[2]) * z + P.t[0];
  const float Y = (P.r[3] * x + P.r[4] * y + P.r[5]) * z + P.t[1];
  const float Z = (P.r[6] * x + P.r[7] * y + P.r[8]) * z + P.t[2];
  const float safe_z = std::fabs(Z) < 1e-6f ? 1e-6f : Z;
  *u = X / safe_z;
  *v = Y / safe_z;
  return Z;
}

// The bilinear taps of grid_sample (align_corners = true, zeros outside) at
// source pixel (u, v): the top-left tap and the weights of (x0, y0), (x0 +
// 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1). The forward and the backward
// kernels sample through it.
struct BilinearTaps {
  int64_t x0 = 0, y0 = 0;
  float w[4] = {0.f, 0.f, 0.f, 0.f};
};

// False where no tap lies inside the Hs x Ws source (NaN included).
inline __attribute__((always_inline)) bool TapsAt(float u, float v, int64_t Hs, int64_t Ws, BilinearTaps* t) {
  if (!(u > -1.f && u < static_cast<float>(Ws) && v > -1.f && v < static_cast<float>(Hs))) return false;
  const float x0f = std::floor(u), y0f = std::floor(v);
  t->x0 = static_cast<int64_t>(x0f);
  t->y0 = static_cast<int64_t>(y0f);
  const float ax = u - x0f, ay = v - y0f;
  t->w[0] = (1.f - ax) * (1.f - ay);
  t->w[1] = ax * (1.f - ay);
  t->w[2] = (1.f - ax) * ay;
  t->w[3] = ax * ay;
  return true;
}

// Calls f(weight, pixel index yy * Ws + xx) for each tap inside the source.
template <typename F>
inline __attribute__((always_inline)) void ForEachTapInside(const BilinearTaps& t, int64_t Hs, int64_t Ws, F&& f) {
  for (int j = 0; j < 2; ++j) {
    const int64_t yy = t.y0 + j;
    if (yy < 0 || yy >= Hs) continue;
    for (int i = 0; i < 2; ++i) {
      const int64_t xx = t.x0 + i;
      if (xx < 0 || xx >= Ws) continue;
      f(t.w[2 * j + i], yy * Ws + xx);
    }
  }
}

// One output pixel: project, sample the channels-last source [Hs, Ws, C]
// bilinearly (grid_sample, align_corners = true, zeros outside), correlate
// with the reference channels into corr[0, groups) (the group means) and
// return the valid flag. Kc: channels at compile time (0: runtime C).
template <int Kc>
inline __attribute__((always_inline)) float Pixel(const Projection& P, float x, float y, float z, const float* src,
                                                  int64_t Hs, int64_t Ws, int64_t C_runtime, const float* ref,
                                                  int64_t groups, float inv, float* corr) {
  const int64_t C = Kc > 0 ? Kc : C_runtime;
  float u, v;
  const float Z = ProjectToSource(P, x, y, z, &u, &v);
  const float valid = (Z > 1e-6f && u >= -0.5f && u <= Ws - 0.5f && v >= -0.5f && v <= Hs - 0.5f) ? 1.f : 0.f;
  float s[Kc > 0 ? Kc : 64];  // C <= 64 (UsesFusedWarpCorrelation)
  for (int64_t c = 0; c < C; ++c) s[c] = 0.f;
  BilinearTaps taps;
  if (TapsAt(u, v, Hs, Ws, &taps)) {
    const int64_t x0 = taps.x0, y0 = taps.y0;
    const float w00 = taps.w[0], w01 = taps.w[1], w10 = taps.w[2], w11 = taps.w[3];
    if (x0 >= 0 && x0 + 1 < Ws && y0 >= 0 && y0 + 1 < Hs) {  // interior: all four taps
      const float* a = src + (y0 * Ws + x0) * C;
      const float* b = a + C;
      const float* c2 = a + Ws * C;
      const float* d2 = c2 + C;
      for (int64_t c = 0; c < C; ++c) s[c] = w00 * a[c] + w01 * b[c] + w10 * c2[c] + w11 * d2[c];
    } else {
      ForEachTapInside(taps, Hs, Ws, [&](float w, int64_t at) {
        const float* t = src + at * C;
        for (int64_t c = 0; c < C; ++c) s[c] += w * t[c];
      });
    }
  }
  const int64_t Cg = C / groups;
  for (int64_t g = 0; g < groups; ++g) {
    float acc = 0.f;
    for (int64_t c = g * Cg; c < (g + 1) * Cg; ++c) acc += ref[c] * s[c];
    corr[g] = acc * inv;
  }
  return valid;
}

// Where a row's results go: written out (correlation [B, G, D, H, W] and
// valid [B, D, H, W]), or accumulated into the cost volume's weighted sums
// (numerator [B, G, D, H, W] += w * correlation, denominator [B, D, H, W] +=
// w, w = view weight [B, H, W] (null: 1) * valid).
struct Sink {
  float* out = nullptr;
  float* valid = nullptr;
  const float* view_weight = nullptr;
  float* numerator = nullptr;
  float* denominator = nullptr;
};

// Where one row's values start: `o` in the [B, G, D, H, W] outputs, `m` in
// the [B, D, H, W] ones, `vw` in the view weights [B, H, W].
struct RowOffsets {
  int64_t o = 0, m = 0, vw = 0;
};

// Row `row` = (b * D + d) * H + y of the kernel's B x D x H rows: its
// projection, y, depths, source, reference and offsets.
struct KernelRow {
  const Projection* P;
  float fy;
  const float *z, *s, *r;
  RowOffsets at;
};

inline __attribute__((always_inline)) KernelRow LocateRow(int64_t row, const Projection* proj, const float* ref,
                                                          const float* src, const float* depth, int64_t D,
                                                          int64_t H, int64_t W, int64_t Hs, int64_t Ws, int64_t C,
                                                          int64_t groups) {
  const int64_t b = row / (D * H), d = (row / H) % D, y = row % H;
  return {proj + b,
          static_cast<float>(y),
          depth + row * W,
          src + b * Hs * Ws * C,
          ref + (b * H + y) * W * C,
          {(b * groups * D + d) * H * W + y * W, row * W, (b * H + y) * W}};
}

// Pixels x in [x_begin, x_end) of one row.
template <int Kc>
inline __attribute__((always_inline)) void Row(const Projection& P, float fy, const float* z, const float* s,
                                               int64_t Hs, int64_t Ws, int64_t C, const float* r, int64_t groups,
                                               float inv, int64_t plane, const Sink& sink, const RowOffsets& at,
                                               int64_t x_begin, int64_t x_end) {
  const int64_t o = at.o, m = at.m, vw = at.vw;
  float corr[64];  // groups <= C <= 64
  for (int64_t x = x_begin; x < x_end; ++x) {
    const float valid = Pixel<Kc>(P, static_cast<float>(x), fy, z[x], s, Hs, Ws, C, r + x * C, groups, inv, corr);
    if (sink.numerator == nullptr) {
      for (int64_t g = 0; g < groups; ++g) sink.out[o + x + g * plane] = corr[g];
      sink.valid[m + x] = valid;
      continue;
    }
    const float w = valid * (sink.view_weight ? sink.view_weight[vw + x] : 1.f);
    if (w == 0.f) continue;
    for (int64_t g = 0; g < groups; ++g) sink.numerator[o + x + g * plane] += w * corr[g];
    sink.denominator[m + x] += w;
  }
}

// Rows [begin, end) of the B x D x H rows; per-ISA clones (GCC picks at load
// time: AVX-512, AVX2 or the baseline), Pixel inlined into each.
__attribute__((target_clones("avx512f", "avx2", "default"))) void KernelRows(
    const Projection* proj, const float* ref, const float* src, const float* depth, int64_t D, int64_t H,
    int64_t W, int64_t Hs, int64_t Ws, int64_t C, int64_t groups, const Sink& sink, int64_t begin, int64_t end) {
  const float inv = static_cast<float>(groups) / static_cast<float>(C);
  const int64_t plane = D * H * W;
  for (int64_t row = begin; row < end; ++row) {
    const KernelRow k = LocateRow(row, proj, ref, src, depth, D, H, W, Hs, Ws, C, groups);
    switch (C) {  // the FPN's widths at compile time
      case 8: Row<8>(*k.P, k.fy, k.z, k.s, Hs, Ws, C, k.r, groups, inv, plane, sink, k.at, 0, W); break;
      case 16: Row<16>(*k.P, k.fy, k.z, k.s, Hs, Ws, C, k.r, groups, inv, plane, sink, k.at, 0, W); break;
      case 32: Row<32>(*k.P, k.fy, k.z, k.s, Hs, Ws, C, k.r, groups, inv, plane, sink, k.at, 0, W); break;
      default: Row<0>(*k.P, k.fy, k.z, k.s, Hs, Ws, C, k.r, groups, inv, plane, sink, k.at, 0, W);
    }
  }
}

#if defined(__x86_64__) || defined(__i386__)
// The AVX2 rows: the same operations in the same order as Pixel and Row (no
// FMA contraction, as in the AVX2 clone above; the AVX-512 clone contracts,
// so on such CPUs the volumes differ from that clone's in the last bit), so
// bitwise the same results as the portable rows, with
// eight pixels at a time: their projections as vectors, each pixel's channels
// as vectors, and the eight pixels' group values transposed into the eight
// [.., D, H, W] planes at once. For groups == 8 and C = 8, 16 or 32 (the
// paper preset's stages); Pixel serves the border taps and the row's tail.
constexpr int64_t kSimdGroups = 8;

// In each 128-bit half, the 4x4 transpose of the rows a, b, c, d:
// out[k] = (a_k, b_k, c_k, d_k | a_{4+k}, b_{4+k}, c_{4+k}, d_{4+k}).
__attribute__((target("avx2"), always_inline)) inline void TransposeHalves4x4(__m256 a, __m256 b, __m256 c,
                                                                              __m256 d, __m256 out[4]) {
  const __m256 t0 = _mm256_unpacklo_ps(a, b), t1 = _mm256_unpackhi_ps(a, b);
  const __m256 t2 = _mm256_unpacklo_ps(c, d), t3 = _mm256_unpackhi_ps(c, d);
  out[0] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  out[1] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  out[2] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  out[3] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
}

// A pixel's 8 group values from the products ref * sample of its Kc
// channels (p[Kc / 8]): acc_g = ((0 + p_{g Cg}) + p_{g Cg + 1}) + ..., times inv.
template <int Kc>
__attribute__((target("avx2"), always_inline)) inline __m256 GroupValues(const __m256* p, __m256 inv) {
  const __m256 zero = _mm256_setzero_ps();
  if constexpr (Kc == 8) {
    return _mm256_mul_ps(_mm256_add_ps(zero, p[0]), inv);
  } else if constexpr (Kc == 16) {  // groups [0, 1, 4, 5 | 2, 3, 6, 7] after the shuffles
    const __m256 even = _mm256_shuffle_ps(p[0], p[1], _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 odd = _mm256_shuffle_ps(p[0], p[1], _MM_SHUFFLE(3, 1, 3, 1));
    const __m256 acc = _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(zero, even), odd), inv);
    return _mm256_permutevar8x32_ps(acc, _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7));
  } else {  // Kc == 32: q[k] holds channel k of each group, groups [0, 2, 4, 6 | 1, 3, 5, 7]
    __m256 q[4];
    TransposeHalves4x4(p[0], p[1], p[2], p[3], q);
    const __m256 acc =
        _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_add_ps(zero, q[0]), q[1]), q[2]), q[3]), inv);
    return _mm256_permutevar8x32_ps(acc, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
  }
}

// rows[i] (pixel i's 8 group values) -> rows[g] (group g's 8 pixels).
__attribute__((target("avx2"), always_inline)) inline void Transpose8x8(__m256 rows[8]) {
  __m256 lo[4], hi[4];
  TransposeHalves4x4(rows[0], rows[1], rows[2], rows[3], lo);
  TransposeHalves4x4(rows[4], rows[5], rows[6], rows[7], hi);
  for (int k = 0; k < 4; ++k) {
    rows[k] = _mm256_permute2f128_ps(lo[k], hi[k], 0x20);
    rows[k + 4] = _mm256_permute2f128_ps(lo[k], hi[k], 0x31);
  }
}

// Coordinate i of the source point: ((r_i0 x + r_i1 y) + r_i2) z + t_i.
__attribute__((target("avx2"), always_inline)) inline __m256 ProjectedCoordinate(const Projection& P, int i,
                                                                                 __m256 xs, __m256 y, __m256 zs) {
  const __m256 a = _mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(P.r[3 * i]), xs),
                                 _mm256_mul_ps(_mm256_set1_ps(P.r[3 * i + 1]), y));
  return _mm256_add_ps(_mm256_mul_ps(_mm256_add_ps(a, _mm256_set1_ps(P.r[3 * i + 2])), zs), _mm256_set1_ps(P.t[i]));
}

// The projections of eight reference pixels [x, x + 8) of a row at depths
// z[x ..] into the source, as vectors with Pixel's scalar operations in its
// order (no FMA contraction): Pixel's valid flag, whether some tap lies
// inside the source, whether all four do (Pixel's interior case), and the
// interior lanes' tap weights and top-left corners (0 in other lanes). The
// forward's rows and the mean's backward both sample through it.
struct EightTaps {
  __m256 valid, inside, interior;  // lane masks
  alignas(32) float w00[8], w01[8], w10[8], w11[8];
  alignas(32) int32_t x0[8], y0[8];
};

__attribute__((target("avx2"), always_inline)) inline void ProjectEight(const Projection& P, float fy, const float* z,
                                                                        int64_t x, int64_t Hs, int64_t Ws,
                                                                        EightTaps* t) {
  const __m256 xs = _mm256_cvtepi32_ps(_mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(x)),
                                                        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)));
  const __m256 zs = _mm256_loadu_ps(z + x);
  const __m256 vy = _mm256_set1_ps(fy);
  const __m256 X = ProjectedCoordinate(P, 0, xs, vy, zs), Y = ProjectedCoordinate(P, 1, xs, vy, zs);
  const __m256 Z = ProjectedCoordinate(P, 2, xs, vy, zs);
  const __m256 eps = _mm256_set1_ps(1e-6f);
  const __m256 abs_z = _mm256_andnot_ps(_mm256_set1_ps(-0.f), Z);
  const __m256 safe_z = _mm256_blendv_ps(Z, eps, _mm256_cmp_ps(abs_z, eps, _CMP_LT_OQ));
  const __m256 u = _mm256_div_ps(X, safe_z), v = _mm256_div_ps(Y, safe_z);
  const float ws = static_cast<float>(Ws), hs = static_cast<float>(Hs);
  const __m256 half = _mm256_set1_ps(-0.5f);
  __m256 valid = _mm256_and_ps(_mm256_cmp_ps(Z, eps, _CMP_GT_OQ), _mm256_cmp_ps(u, half, _CMP_GE_OQ));
  valid = _mm256_and_ps(valid, _mm256_cmp_ps(u, _mm256_set1_ps(ws - 0.5f), _CMP_LE_OQ));
  valid = _mm256_and_ps(valid, _mm256_cmp_ps(v, half, _CMP_GE_OQ));
  t->valid = _mm256_and_ps(valid, _mm256_cmp_ps(v, _mm256_set1_ps(hs - 0.5f), _CMP_LE_OQ));
  const __m256 minus_one = _mm256_set1_ps(-1.f);
  t->inside = _mm256_and_ps(
      _mm256_and_ps(_mm256_cmp_ps(u, minus_one, _CMP_GT_OQ), _mm256_cmp_ps(u, _mm256_set1_ps(ws), _CMP_LT_OQ)),
      _mm256_and_ps(_mm256_cmp_ps(v, minus_one, _CMP_GT_OQ), _mm256_cmp_ps(v, _mm256_set1_ps(hs), _CMP_LT_OQ)));
  const __m256 x0f = _mm256_floor_ps(u), y0f = _mm256_floor_ps(v);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.f);
  t->interior = _mm256_and_ps(
      t->inside, _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(x0f, zero, _CMP_GE_OQ),
                                             _mm256_cmp_ps(x0f, _mm256_set1_ps(ws - 2.f), _CMP_LE_OQ)),
                               _mm256_and_ps(_mm256_cmp_ps(y0f, zero, _CMP_GE_OQ),
                                             _mm256_cmp_ps(y0f, _mm256_set1_ps(hs - 2.f), _CMP_LE_OQ))));
  const __m256 ax = _mm256_sub_ps(u, x0f), ay = _mm256_sub_ps(v, y0f);
  const __m256 bx = _mm256_sub_ps(one, ax), by = _mm256_sub_ps(one, ay);
  _mm256_store_ps(t->w00, _mm256_mul_ps(bx, by));
  _mm256_store_ps(t->w01, _mm256_mul_ps(ax, by));
  _mm256_store_ps(t->w10, _mm256_mul_ps(bx, ay));
  _mm256_store_ps(t->w11, _mm256_mul_ps(ax, ay));
  _mm256_store_si256(reinterpret_cast<__m256i*>(t->x0), _mm256_cvttps_epi32(_mm256_and_ps(t->interior, x0f)));
  _mm256_store_si256(reinterpret_cast<__m256i*>(t->y0), _mm256_cvttps_epi32(_mm256_and_ps(t->interior, y0f)));
}

// The sample of Kc channels where all four taps lie inside the source (a:
// the top-left tap's channels in the channels-last source of width Ws), in
// Pixel's order ((w00 a + w01 b) + w10 c) + w11 d, and its products with the
// reference channels, eight channels a vector.
template <int Kc>
__attribute__((target("avx2"), always_inline)) inline void InteriorSampleAvx2(const float* a, int64_t Ws, float w00,
                                                                              float w01, float w10, float w11,
                                                                              const float* ref, __m256* sample,
                                                                              __m256* prod) {
  const float* b = a + Kc;
  const float* c = a + Ws * Kc;
  const float* d = c + Kc;
  const __m256 v00 = _mm256_set1_ps(w00), v01 = _mm256_set1_ps(w01);
  const __m256 v10 = _mm256_set1_ps(w10), v11 = _mm256_set1_ps(w11);
  for (int k = 0; k < Kc / 8; ++k) {
    __m256 t =
        _mm256_add_ps(_mm256_mul_ps(v00, _mm256_loadu_ps(a + 8 * k)), _mm256_mul_ps(v01, _mm256_loadu_ps(b + 8 * k)));
    t = _mm256_add_ps(t, _mm256_mul_ps(v10, _mm256_loadu_ps(c + 8 * k)));
    sample[k] = _mm256_add_ps(t, _mm256_mul_ps(v11, _mm256_loadu_ps(d + 8 * k)));
    prod[k] = _mm256_mul_ps(_mm256_loadu_ps(ref + 8 * k), sample[k]);
  }
}

// Pixels [x, x + 8) of one row.
template <int Kc>
__attribute__((target("avx2"), always_inline)) inline void EightPixelsAvx2(const Projection& P, float fy,
                                                                           const float* z, const float* s, int64_t Hs,
                                                                           int64_t Ws, const float* r, float inv,
                                                                           int64_t plane, const Sink& sink,
                                                                           const RowOffsets& at, int64_t x) {
  constexpr int kVectors = Kc / 8;
  EightTaps taps;
  ProjectEight(P, fy, z, x, Hs, Ws, &taps);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.f);
  const __m256 valid = _mm256_and_ps(taps.valid, one);
  const int inside_bits = _mm256_movemask_ps(taps.inside), interior_bits = _mm256_movemask_ps(taps.interior);
  const float *w00 = taps.w00, *w01 = taps.w01, *w10 = taps.w10, *w11 = taps.w11;
  const int32_t *x0 = taps.x0, *y0 = taps.y0;
  const __m256 vinv = _mm256_set1_ps(inv);
  __m256 rows[8];
  for (int i = 0; i < 8; ++i) {
    const float* ref = r + (x + i) * Kc;
    if ((inside_bits >> i & 1) && !(interior_bits >> i & 1)) {  // a border tap: Pixel's own case
      alignas(32) float corr[kSimdGroups];
      Pixel<Kc>(P, static_cast<float>(x + i), fy, z[x + i], s, Hs, Ws, Kc, ref, kSimdGroups, inv, corr);
      rows[i] = _mm256_load_ps(corr);
      continue;
    }
    __m256 p[kVectors];
    if (interior_bits >> i & 1) {
      __m256 sample[kVectors];
      InteriorSampleAvx2<Kc>(s + (static_cast<int64_t>(y0[i]) * Ws + x0[i]) * Kc, Ws, w00[i], w01[i], w10[i], w11[i],
                             ref, sample, p);
    } else {  // outside the source: the sample is 0
      for (int k = 0; k < kVectors; ++k) p[k] = _mm256_mul_ps(_mm256_loadu_ps(ref + 8 * k), zero);
    }
    rows[i] = GroupValues<Kc>(p, vinv);
  }
  Transpose8x8(rows);  // rows[g]: group g of the 8 pixels
  if (sink.numerator == nullptr) {
    for (int g = 0; g < 8; ++g) _mm256_storeu_ps(sink.out + at.o + x + g * plane, rows[g]);
    _mm256_storeu_ps(sink.valid + at.m + x, valid);
    return;
  }
  const __m256 w = _mm256_mul_ps(valid, sink.view_weight ? _mm256_loadu_ps(sink.view_weight + at.vw + x) : one);
  const __m256 add = _mm256_cmp_ps(w, zero, _CMP_NEQ_UQ);  // Row skips w == 0
  if (_mm256_movemask_ps(add) == 0) return;
  for (int g = 0; g < 8; ++g) {
    float* n = sink.numerator + at.o + x + g * plane;
    const __m256 old = _mm256_loadu_ps(n);
    _mm256_storeu_ps(n, _mm256_blendv_ps(old, _mm256_add_ps(old, _mm256_mul_ps(w, rows[g])), add));
  }
  float* den = sink.denominator + at.m + x;
  const __m256 old = _mm256_loadu_ps(den);
  _mm256_storeu_ps(den, _mm256_blendv_ps(old, _mm256_add_ps(old, w), add));
}

template <int Kc>
__attribute__((target("avx2"))) void RowAvx2(const Projection& P, float fy, const float* z, const float* s,
                                               int64_t Hs, int64_t Ws, const float* r, float inv, int64_t W,
                                               int64_t plane, const Sink& sink, const RowOffsets& at) {
  int64_t x = 0;
  for (; x + 8 <= W; x += 8) EightPixelsAvx2<Kc>(P, fy, z, s, Hs, Ws, r, inv, plane, sink, at, x);
  Row<Kc>(P, fy, z, s, Hs, Ws, Kc, r, kSimdGroups, inv, plane, sink, at, x, W);
}

// KernelRows for groups == kSimdGroups and C = 8, 16 or 32 on AVX2.
__attribute__((target("avx2"))) void KernelRowsAvx2(const Projection* proj, const float* ref, const float* src,
                                                    const float* depth, int64_t D, int64_t H, int64_t W,
                                                    int64_t Hs, int64_t Ws, int64_t C, const Sink& sink,
                                                    int64_t begin, int64_t end) {
  const float inv = static_cast<float>(kSimdGroups) / static_cast<float>(C);
  const int64_t plane = D * H * W;
  for (int64_t row = begin; row < end; ++row) {
    const KernelRow k = LocateRow(row, proj, ref, src, depth, D, H, W, Hs, Ws, C, kSimdGroups);
    switch (C) {
      case 8: RowAvx2<8>(*k.P, k.fy, k.z, k.s, Hs, Ws, k.r, inv, W, plane, sink, k.at); break;
      case 16: RowAvx2<16>(*k.P, k.fy, k.z, k.s, Hs, Ws, k.r, inv, W, plane, sink, k.at); break;
      default: RowAvx2<32>(*k.P, k.fy, k.z, k.s, Hs, Ws, k.r, inv, W, plane, sink, k.at);
    }
  }
}

bool UsesAvx2Rows(int64_t C, int64_t groups) {
  return g_simd.load() && groups == kSimdGroups && (C == 8 || C == 16 || C == 32) && CpuHasAvx2();
}
#else
bool UsesAvx2Rows(int64_t, int64_t) { return false; }
#endif

// Each batch item's reference-to-source projection.
std::vector<Projection> Projections(const torch::Tensor& src_proj, const torch::Tensor& ref_proj) {
  const torch::Tensor m = RelativeProjection(src_proj, ref_proj).to(torch::kFloat32).contiguous();
  std::vector<Projection> proj(m.size(0));
  for (size_t b = 0; b < proj.size(); ++b) {
    const float* e = m.data_ptr<float>() + b * 16;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) proj[b].r[3 * i + j] = e[4 * i + j];
      proj[b].t[i] = e[4 * i + 3];
    }
  }
  return proj;
}

// The kernel over every row of ref [B, C, H, W], src [B, C, Hs, Ws], depth
// [B, D, H, W] (float32, CPU) into `sink`.
void RunKernel(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& src_proj,
               const torch::Tensor& ref_proj, const torch::Tensor& depth, int64_t groups, const Sink& sink) {
  const int64_t B = ref.size(0), C = ref.size(1), H = ref.size(2), W = ref.size(3);
  const int64_t Hs = src.size(2), Ws = src.size(3), D = depth.size(1);
  const std::vector<Projection> proj = Projections(src_proj, ref_proj);
  const torch::Tensor ref_last = ref.permute({0, 2, 3, 1}).contiguous();  // [B, H, W, C]
  const torch::Tensor src_last = src.permute({0, 2, 3, 1}).contiguous();  // [B, Hs, Ws, C]
  const float* rp = ref_last.data_ptr<float>();
  const float* sp = src_last.data_ptr<float>();
  const float* zp = depth.data_ptr<float>();
  const bool avx2 = UsesAvx2Rows(C, groups);
  ParallelForChunks(B * D * H, [&](int64_t, int64_t begin, int64_t end) {
#if defined(__x86_64__) || defined(__i386__)
    if (avx2) return KernelRowsAvx2(proj.data(), rp, sp, zp, D, H, W, Hs, Ws, C, sink, begin, end);
#endif
    KernelRows(proj.data(), rp, sp, zp, D, H, W, Hs, Ws, C, groups, sink, begin, end);
  });
}

void CheckInputs(const torch::Tensor& ref, const torch::Tensor& src, int64_t groups) {
  TORCH_CHECK(ref.dim() == 4 && src.dim() == 4 && ref.size(0) == src.size(0) && ref.size(1) == src.size(1),
              "WarpedGroupCorrelation expects ref [B, C, H, W] and src [B, C, Hs, Ws], got ", ref.sizes(), " and ",
              src.sizes());
  TORCH_CHECK(ref.size(1) % groups == 0, "WarpedGroupCorrelation: ", groups, " groups do not divide ", ref.size(1),
              " channels");
}

void CheckDepth(const torch::Tensor& ref, const torch::Tensor& depth) {
  TORCH_CHECK(depth.dim() == 4 && depth.size(0) == ref.size(0) && depth.size(2) == ref.size(2) &&
                  depth.size(3) == ref.size(3),
              "WarpedGroupCorrelation: depth ", depth.sizes(), " does not match the reference ", ref.sizes());
}

// -> [B, G, D, H, W]; *valid [B, D, H, W].
torch::Tensor FusedKernel(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& src_proj,
                          const torch::Tensor& ref_proj, const torch::Tensor& depth, int64_t groups,
                          torch::Tensor* valid) {
  CheckDepth(ref, depth);
  const int64_t B = ref.size(0), H = ref.size(2), W = ref.size(3), D = depth.size(1);
  torch::Tensor out = torch::empty({B, groups, D, H, W}, ref.options());
  torch::Tensor mask = torch::empty({B, D, H, W}, ref.options());
  Sink sink;
  sink.out = out.data_ptr<float>();
  sink.valid = mask.data_ptr<float>();
  RunKernel(ref, src, src_proj, ref_proj, depth.contiguous(), groups, sink);
  if (valid) *valid = mask;
  return out;
}

// The fused kernel's backward for the (b, y) rows [begin, end) of B x H:
// with g = grad_out [B, G, D, H, W] over the group's C / G channels,
//   grad_ref[b, y, x, c] += sum_d g[b, group(c), d, y, x] * sample_c
//   grad_src[b, tap, c]  += w_tap * g[b, group(c), d, y, x] * ref[b, y, x, c]
// for each of the sample's bilinear taps inside the source (the sample and
// taps of Pixel). grad_ref [B, H, W, C]: rows are disjoint between threads;
// grad_src [B, Hs, Ws, C]: the calling thread's own buffer.
void BackwardRows(const Projection* proj, const float* ref, const float* src, const float* depth,
                  const float* grad_out, int64_t D, int64_t H, int64_t W, int64_t Hs, int64_t Ws, int64_t C,
                  int64_t groups, float* grad_ref, float* grad_src, int64_t begin, int64_t end) {
  const int64_t Cg = C / groups;
  const float inv = static_cast<float>(groups) / static_cast<float>(C);
  float g[64];  // per channel: its group's gradient over C / G (C <= 64)
  for (int64_t row = begin; row < end; ++row) {
    const int64_t b = row / H, y = row % H;
    const float* s = src + b * Hs * Ws * C;
    float* gs = grad_src + b * Hs * Ws * C;
    for (int64_t d = 0; d < D; ++d) {
      const float* z = depth + ((b * D + d) * H + y) * W;
      const float* go = grad_out + ((b * groups * D + d) * H + y) * W;  // group 0's row; group k's is k * D * H * W further
      for (int64_t x = 0; x < W; ++x) {
        float u, v;
        ProjectToSource(proj[b], static_cast<float>(x), static_cast<float>(y), z[x], &u, &v);
        BilinearTaps taps;
        if (!TapsAt(u, v, Hs, Ws, &taps)) continue;
        bool any = false;
        for (int64_t k = 0; k < groups; ++k) {
          const float gk = go[k * D * H * W + x] * inv;
          any |= gk != 0.f;
          for (int64_t c = k * Cg; c < (k + 1) * Cg; ++c) g[c] = gk;
        }
        if (!any) continue;
        const float* r = ref + ((b * H + y) * W + x) * C;
        float* gr = grad_ref + ((b * H + y) * W + x) * C;
        ForEachTapInside(taps, Hs, Ws, [&](float w, int64_t at) {
          const float* t = s + at * C;
          float* gt = gs + at * C;
          for (int64_t c = 0; c < C; ++c) {
            const float wg = w * g[c];
            gr[c] += wg * t[c];
            gt[c] += wg * r[c];
          }
        });
      }
    }
  }
}

// Gradients of ref [B, C, H, W] and src [B, C, Hs, Ws] from grad_out [B, G, D, H, W].
std::pair<torch::Tensor, torch::Tensor> FusedKernelBackward(const torch::Tensor& ref, const torch::Tensor& src,
                                                            const torch::Tensor& src_proj,
                                                            const torch::Tensor& ref_proj, const torch::Tensor& depth,
                                                            int64_t groups, const torch::Tensor& grad_out) {
  const int64_t B = ref.size(0), C = ref.size(1), H = ref.size(2), W = ref.size(3);
  const int64_t Hs = src.size(2), Ws = src.size(3), D = depth.size(1);
  const std::vector<Projection> proj = Projections(src_proj, ref_proj);
  const torch::Tensor ref_last = ref.permute({0, 2, 3, 1}).contiguous();  // [B, H, W, C]
  const torch::Tensor src_last = src.permute({0, 2, 3, 1}).contiguous();  // [B, Hs, Ws, C]
  const torch::Tensor go = grad_out.to(torch::kFloat32).contiguous();
  const torch::Tensor z = depth.contiguous();
  torch::Tensor grad_ref = torch::zeros({B, H, W, C}, ref_last.options());
  // One source gradient per thread (the taps of different rows meet), summed after.
  torch::Tensor grad_src = torch::zeros({ParallelChunkThreads(), B, Hs, Ws, C}, src_last.options());
  ParallelForChunks(B * H, [&](int64_t t, int64_t begin, int64_t end) {
    BackwardRows(proj.data(), ref_last.data_ptr<float>(), src_last.data_ptr<float>(), z.data_ptr<float>(),
                 go.data_ptr<float>(), D, H, W, Hs, Ws, C, groups, grad_ref.data_ptr<float>(),
                 grad_src.data_ptr<float>() + t * B * Hs * Ws * C, begin, end);
  });
  return {grad_ref.permute({0, 3, 1, 2}).contiguous(), grad_src.sum(0).permute({0, 3, 1, 2}).contiguous()};
}

// The fused kernel under autograd (training): forward as at inference, the
// gradients of ref and src by FusedKernelBackward (the depths and cameras
// take none); outputs the correlation and the valid flag (not differentiable).
class FusedWarpCorrelationFunction : public torch::autograd::Function<FusedWarpCorrelationFunction> {
 public:
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& ref,
                                                const torch::Tensor& src, const torch::Tensor& src_proj,
                                                const torch::Tensor& ref_proj, const torch::Tensor& depth,
                                                int64_t groups) {
    torch::Tensor valid;
    const torch::Tensor out = FusedKernel(ref, src, src_proj, ref_proj, depth, groups, &valid);
    ctx->save_for_backward({ref, src, src_proj, ref_proj, depth});
    ctx->saved_data["groups"] = groups;
    ctx->mark_non_differentiable({valid});
    return {out, valid};
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list saved = ctx->get_saved_variables();
    torch::Tensor grad_ref, grad_src;
    if (grads[0].defined()) {
      std::tie(grad_ref, grad_src) = FusedKernelBackward(saved[0], saved[1], saved[2], saved[3], saved[4],
                                                         ctx->saved_data["groups"].toInt(), grads[0]);
    }
    return {grad_ref, grad_src, torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

// The taps of the reference pixel (x, y) at depth z where its sample is valid
// (Pixel's valid flag: in front of the source, within half a pixel of its
// image); false, the taps untouched, where it is not.
inline __attribute__((always_inline)) bool ValidSampleTaps(const Projection& P, float x, float y, float z,
                                                           int64_t Hs, int64_t Ws, BilinearTaps* taps) {
  float u, v;
  const float Z = ProjectToSource(P, x, y, z, &u, &v);
  if (!(Z > 1e-6f && u >= -0.5f && u <= Ws - 0.5f && v >= -0.5f && v <= Hs - 0.5f)) return false;
  return TapsAt(u, v, Hs, Ws, taps);
}

// Strides of grad_mean [B, G, D, H, W] as autograd hands it over: contiguous,
// or channels-last (oneDNN's backward of the Cost Transformer's patch
// embedding, where PatchEmbedding3d declines, gives each voxel's G values
// side by side) read as it is, with no copy.
struct VolumeStrides {
  int64_t b, g, d, y, x;
  int64_t Row(int64_t bb, int64_t dd, int64_t yy) const { return bb * b + dd * d + yy * y; }
};

// The view-weighted mean's backward for one source (WarpedCorrelationMean),
// rows (b, y) [begin, end) of B x H. With a = view weight (1 where none)
// where the sample is valid, V the mean and n its denominator (sum of the
// sources' a + eps), g = grad_mean [B, G, D, H, W] and c the source's
// correlation (recomputed: the samples and taps of Pixel), g laid out by
// `grad_strides`:
//   grad_weight[b, y, x] += sum_{g, d} valid g (c - V) / n
//   grad_ref[b, y, x, ch] += sum_d a g / n * inv * sample_ch
//   grad_src[b, tap, ch]  += w_tap a g / n * inv * ref[b, y, x, ch]
// over each group's channels ch. grad_ref [B, H, W, C] and grad_weight
// [B, H, W] (null: no view weight): rows are disjoint between threads;
// grad_src [B, Hs, Ws, C]: the calling thread's own buffer.
template <int Kc>
inline __attribute__((always_inline)) void MeanBackwardRow(const Projection& P, int64_t b, int64_t y,
                                                           const float* ref, const float* src, const float* depth,
                                                           const float* grad, const VolumeStrides& grad_strides,
                                                           const float* norm, const float* mean,
                                                           const float* view_weight, int64_t D, int64_t H, int64_t W,
                                                           int64_t Hs, int64_t Ws, int64_t C_runtime, int64_t groups,
                                                           float* grad_ref, float* grad_src, float* grad_weight) {
  const int64_t C = Kc > 0 ? Kc : C_runtime, Cg = C / groups, plane = D * H * W;
  const float inv = static_cast<float>(groups) / static_cast<float>(C);
  const float* s = src + b * Hs * Ws * C;
  float* gs = grad_src + b * Hs * Ws * C;
  float sample[Kc > 0 ? Kc : 64], g[Kc > 0 ? Kc : 64];  // C <= 64
  for (int64_t d = 0; d < D; ++d) {
    const int64_t at = (b * D + d) * H * W + y * W;                  // [B, D, H, W]
    const int64_t go = (b * groups * D + d) * H * W + y * W;          // group 0 of [B, G, D, H, W]
    const float* grad_row = grad + grad_strides.Row(b, d, y);
    for (int64_t x = 0; x < W; ++x) {
      BilinearTaps taps;
      if (!ValidSampleTaps(P, static_cast<float>(x), static_cast<float>(y), depth[at + x], Hs, Ws, &taps)) continue;
      for (int64_t c = 0; c < C; ++c) sample[c] = 0.f;
      ForEachTapInside(taps, Hs, Ws, [&](float w, int64_t tap) {
        const float* t = s + tap * C;
        for (int64_t c = 0; c < C; ++c) sample[c] += w * t[c];
      });
      const float* r = ref + ((b * H + y) * W + x) * C;
      const float inv_norm = 1.f / norm[at + x];
      const float a = view_weight ? view_weight[(b * H + y) * W + x] : 1.f;
      float gw = 0.f;
      bool any = false;
      for (int64_t k = 0; k < groups; ++k) {
        float corr = 0.f;
        for (int64_t c = k * Cg; c < (k + 1) * Cg; ++c) corr += r[c] * sample[c];
        const float gn = grad_row[k * grad_strides.g + x * grad_strides.x] * inv_norm;
        gw += gn * (corr * inv - mean[go + k * plane + x]);
        const float gk = gn * a * inv;
        any |= gk != 0.f;
        for (int64_t c = k * Cg; c < (k + 1) * Cg; ++c) g[c] = gk;
      }
      if (grad_weight) grad_weight[(b * H + y) * W + x] += gw;
      if (!any) continue;
      float* gr = grad_ref + ((b * H + y) * W + x) * C;
      for (int64_t c = 0; c < C; ++c) gr[c] += g[c] * sample[c];
      ForEachTapInside(taps, Hs, Ws, [&](float w, int64_t tap) {
        float* gt = gs + tap * C;
        for (int64_t c = 0; c < C; ++c) gt[c] += w * g[c] * r[c];
      });
    }
  }
}

#if defined(__x86_64__) || defined(__i386__)
// The AVX2 backward of the view-weighted mean (MeanBackwardRow's sums) for 8
// groups of Kc = 8, 16 or 32 channels. The correlation is recomputed bitwise
// as the forward's AVX2 rows compute it (EightPixelsAvx2's projections,
// samples and products in its order for the interior, Pixel at the border; no
// FMA contraction): with one valid source the view weight's gradient is a sum
// of c - mean, which cancels to a few ulps of c, so the c of the forward's mean
// must come back exactly.
//
// What the two scatters of one valid voxel need: its sample's taps (offsets
// into the channels-last source, weights), the sample and its reference
// channels, and gk, the gradient of its 8 group values (a g / n * inv).
struct VoxelTaps {
  float w[4] = {0.f, 0.f, 0.f, 0.f};
  int64_t at[4];
  int count = 0;
};

// The four taps of an interior sample whose top-left tap starts at `top_left`
// in the channels-last source of width Ws (Kc channels a pixel).
template <int Kc>
VoxelTaps InteriorTaps(int64_t top_left, int64_t Ws, float w00, float w01, float w10, float w11) {
  return {{w00, w01, w10, w11}, {top_left, top_left + Kc, top_left + Ws * Kc, top_left + Ws * Kc + Kc}, 4};
}

// grad_ref[voxel] += spread(gk) * sample; grad_src[tap] += w_tap spread(gk) * ref.
template <int Kc>
__attribute__((target("avx2"), always_inline)) inline void ScatterVoxelGradients(
    const VoxelTaps& taps, const __m256* sample, const float* r, __m256 gk, const __m256i* spread, float* gr,
    float* gs) {
  constexpr int KV = Kc / 8;
  __m256 g_ref[KV];
  for (int k = 0; k < KV; ++k) {
    const __m256 g = _mm256_permutevar8x32_ps(gk, spread[k]);
    _mm256_storeu_ps(gr + 8 * k, _mm256_add_ps(_mm256_loadu_ps(gr + 8 * k), _mm256_mul_ps(g, sample[k])));
    g_ref[k] = _mm256_mul_ps(g, _mm256_loadu_ps(r + 8 * k));
  }
  for (int t = 0; t < taps.count; ++t) {
    const __m256 vw = _mm256_set1_ps(taps.w[t]);
    float* gt = gs + taps.at[t];
    for (int k = 0; k < KV; ++k) {
      _mm256_storeu_ps(gt + 8 * k, _mm256_add_ps(_mm256_loadu_ps(gt + 8 * k), _mm256_mul_ps(vw, g_ref[k])));
    }
  }
}

// A border voxel's (some tap outside the source) correlation, by Pixel, and
// its taps and sample.
template <int Kc>
__attribute__((target("avx2"), always_inline)) inline __m256 BorderVoxel(const Projection& P, float x, float y,
                                                                         float z, const BilinearTaps& bilinear,
                                                                         const float* s, int64_t Hs, int64_t Ws,
                                                                         const float* r, float inv,
                                                                         VoxelTaps* taps, __m256* sample) {
  constexpr int KV = Kc / 8;
  alignas(32) float values[kSimdGroups];
  Pixel<Kc>(P, x, y, z, s, Hs, Ws, Kc, r, kSimdGroups, inv, values);
  taps->count = 0;
  ForEachTapInside(bilinear, Hs, Ws, [&](float w, int64_t tap) {
    taps->w[taps->count] = w;
    taps->at[taps->count++] = tap * Kc;
  });
  for (int k = 0; k < KV; ++k) sample[k] = _mm256_setzero_ps();
  for (int t = 0; t < taps->count; ++t) {
    const __m256 vw = _mm256_set1_ps(taps->w[t]);
    for (int k = 0; k < KV; ++k) {
      sample[k] = _mm256_add_ps(sample[k], _mm256_mul_ps(vw, _mm256_loadu_ps(s + taps->at[t] + 8 * k)));
    }
  }
  return _mm256_load_ps(values);
}

// One row (b, y) of MeanBackwardRow on AVX2 at depth d: what the voxels'
// backward reads and writes (MeanBackwardRow's arguments, the source and its
// gradient buffer of batch item b; at, go and grad_row set for each depth),
// and the permutations spreading a voxel's 8 group values over its channels.
template <int Kc>
struct MeanBackwardRowAvx2Context {
  Projection P;
  int64_t b, y, H, W, Hs, Ws, plane;
  int64_t at, go;  // the row's first voxel in [B, D, H, W] and in group 0 of [B, G, D, H, W]
  const float *ref, *depth, *norm, *mean, *view_weight, *s, *grad_row;
  VolumeStrides grad_strides;
  float *gs, *grad_ref, *grad_weight;
  float inv;
  __m256i spread[Kc / 8];
  __m256i grad_groups, planes;  // the gathers' offsets of a voxel's 8 groups in grad_mean and in mean
};

// One voxel (d, y, x) of MeanBackwardRow on AVX2: its projection and taps
// scalar, the gradients of its 8 groups gathered from their planes (or read
// as one vector, channels-last). The row's tail.
template <int Kc>
__attribute__((target("avx2"))) void MeanBackwardVoxelAvx2(const MeanBackwardRowAvx2Context<Kc>& c, int64_t x) {
  constexpr int KV = Kc / 8;
  BilinearTaps bilinear;
  if (!ValidSampleTaps(c.P, static_cast<float>(x), static_cast<float>(c.y), c.depth[c.at + x], c.Hs, c.Ws, &bilinear))
    return;
  const float* r = c.ref + ((c.b * c.H + c.y) * c.W + x) * Kc;
  VoxelTaps taps;
  __m256 sample[KV];
  __m256 corr;
  const bool interior = bilinear.x0 >= 0 && bilinear.x0 + 1 < c.Ws && bilinear.y0 >= 0 && bilinear.y0 + 1 < c.Hs;
  if (interior) {  // EightPixelsAvx2's sample and products
    const float* w = bilinear.w;
    taps = InteriorTaps<Kc>((bilinear.y0 * c.Ws + bilinear.x0) * Kc, c.Ws, w[0], w[1], w[2], w[3]);
    __m256 prod[KV];
    InteriorSampleAvx2<Kc>(c.s + taps.at[0], c.Ws, w[0], w[1], w[2], w[3], r, sample, prod);
    corr = GroupValues<Kc>(prod, _mm256_set1_ps(c.inv));
  } else {
    corr = BorderVoxel<Kc>(c.P, static_cast<float>(x), static_cast<float>(c.y), c.depth[c.at + x], bilinear, c.s, c.Hs,
                           c.Ws, r, c.inv, &taps, sample);
  }
  const float* gx = c.grad_row + x * c.grad_strides.x;
  const __m256 g8 = c.grad_strides.g == 1 ? _mm256_loadu_ps(gx) : _mm256_i32gather_ps(gx, c.grad_groups, 4);
  const __m256 gn = _mm256_mul_ps(g8, _mm256_div_ps(_mm256_set1_ps(1.f), _mm256_set1_ps(c.norm[c.at + x])));
  const __m256 mn = _mm256_i32gather_ps(c.mean + c.go + x, c.planes, 4);
  if (c.grad_weight)
    c.grad_weight[(c.b * c.H + c.y) * c.W + x] += HorizontalSum(_mm256_mul_ps(gn, _mm256_sub_ps(corr, mn)));
  const float a = c.view_weight ? c.view_weight[(c.b * c.H + c.y) * c.W + x] : 1.f;
  const __m256 gk = _mm256_mul_ps(gn, _mm256_mul_ps(_mm256_set1_ps(a), _mm256_set1_ps(c.inv)));
  if (_mm256_movemask_ps(_mm256_cmp_ps(gk, _mm256_setzero_ps(), _CMP_NEQ_UQ)) == 0) return;
  ScatterVoxelGradients<Kc>(taps, sample, r, gk, c.spread, c.grad_ref + ((c.b * c.H + c.y) * c.W + x) * Kc, c.gs);
}

// Voxels (d, y, x .. x + 7) of MeanBackwardRow on AVX2, grad_mean contiguous
// or channels-last (VolumeStrides: the backward makes it one of the two) read
// as rows contiguous in x or as each voxel's groups side by side: the eight
// projections, validity and interior taps as vectors (EightPixelsAvx2's), the eight
// voxels' group values (correlation, grad_mean, mean) transposed between
// voxel-major and group-major so that the gradient's terms are vectors over
// the voxels; only the scatters go voxel by voxel.
template <int Kc>
__attribute__((target("avx2"))) void MeanBackwardEightAvx2(const MeanBackwardRowAvx2Context<Kc>& c, int64_t x) {
  constexpr int KV = Kc / 8;
  const float fy = static_cast<float>(c.y);
  const float* z = c.depth + c.at;
  EightTaps eight;
  ProjectEight(c.P, fy, z, x, c.Hs, c.Ws, &eight);
  const __m256 valid = eight.valid;  // every valid voxel has a tap inside
  const int valid_bits = _mm256_movemask_ps(valid);
  if (valid_bits == 0) return;
  const int interior_bits = _mm256_movemask_ps(_mm256_and_ps(valid, eight.interior));
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.f);
  const float *w00 = eight.w00, *w01 = eight.w01, *w10 = eight.w10, *w11 = eight.w11;
  const int32_t *x0 = eight.x0, *y0 = eight.y0;
  const __m256 vinv = _mm256_set1_ps(c.inv);
  const float* r = c.ref + ((c.b * c.H + c.y) * c.W + x) * Kc;
  VoxelTaps taps[8];
  __m256 sample[8][KV];
  __m256 corr[8];  // voxel i's 8 group values, then (transposed) group g's 8 voxels
  for (int i = 0; i < 8; ++i) {
    corr[i] = zero;
    if (!(valid_bits >> i & 1)) continue;
    const float* ri = r + i * Kc;
    if (interior_bits >> i & 1) {
      const int64_t top_left = (static_cast<int64_t>(y0[i]) * c.Ws + x0[i]) * Kc;
      taps[i] = InteriorTaps<Kc>(top_left, c.Ws, w00[i], w01[i], w10[i], w11[i]);
      __m256 prod[KV];
      InteriorSampleAvx2<Kc>(c.s + taps[i].at[0], c.Ws, w00[i], w01[i], w10[i], w11[i], ri, sample[i], prod);
      corr[i] = GroupValues<Kc>(prod, vinv);
    } else {  // a border tap: Pixel's own case, its taps as ValidSampleTaps gives them
      const float xi = static_cast<float>(x + i);
      BilinearTaps bilinear;
      ValidSampleTaps(c.P, xi, fy, z[x + i], c.Hs, c.Ws, &bilinear);
      corr[i] = BorderVoxel<Kc>(c.P, xi, fy, z[x + i], bilinear, c.s, c.Hs, c.Ws, ri, c.inv, &taps[i], sample[i]);
    }
  }
  Transpose8x8(corr);
  __m256 g[8], mn[8];  // group-major: g[k] = grad_mean of group k at the 8 voxels
  if (c.grad_strides.x == 1) {
    for (int k = 0; k < 8; ++k) g[k] = _mm256_loadu_ps(c.grad_row + k * c.grad_strides.g + x);
  } else {  // channels-last: voxel i's 8 groups side by side
    for (int i = 0; i < 8; ++i) g[i] = _mm256_loadu_ps(c.grad_row + (x + i) * c.grad_strides.x);
    Transpose8x8(g);
  }
  for (int k = 0; k < 8; ++k) mn[k] = _mm256_loadu_ps(c.mean + c.go + k * c.plane + x);
  const __m256 inv_norm = _mm256_div_ps(one, _mm256_loadu_ps(c.norm + c.at + x));
  const __m256 a = c.view_weight ? _mm256_loadu_ps(c.view_weight + (c.b * c.H + c.y) * c.W + x) : one;
  const __m256 a_inv = _mm256_mul_ps(a, vinv);
  __m256 gw = zero;
  for (int k = 0; k < 8; ++k) {
    const __m256 gn = _mm256_mul_ps(g[k], inv_norm);
    gw = _mm256_add_ps(gw, _mm256_mul_ps(gn, _mm256_sub_ps(corr[k], mn[k])));
    g[k] = _mm256_mul_ps(gn, a_inv);  // gk, group-major
  }
  if (c.grad_weight) {
    float* gwp = c.grad_weight + (c.b * c.H + c.y) * c.W + x;
    const __m256 old = _mm256_loadu_ps(gwp);
    _mm256_storeu_ps(gwp, _mm256_blendv_ps(old, _mm256_add_ps(old, gw), valid));
  }
  Transpose8x8(g);  // g[i]: voxel i's 8 gk
  float* gr = c.grad_ref + ((c.b * c.H + c.y) * c.W + x) * Kc;
  for (int i = 0; i < 8; ++i) {
    if (!(valid_bits >> i & 1)) continue;
    if (_mm256_movemask_ps(_mm256_cmp_ps(g[i], zero, _CMP_NEQ_UQ)) == 0) continue;
    ScatterVoxelGradients<Kc>(taps[i], sample[i], r + i * Kc, g[i], c.spread, gr + i * Kc, c.gs);
  }
}

// MeanBackwardRow on AVX2 for 8 groups of Kc = 8, 16 or 32 channels: eight
// voxels at a time, voxel by voxel for the row's tail.
template <int Kc>
__attribute__((target("avx2"))) void MeanBackwardRowAvx2(const Projection& P, int64_t b, int64_t y, const float* ref,
                                                         const float* src, const float* depth, const float* grad,
                                                         const VolumeStrides& grad_strides, const float* norm,
                                                         const float* mean, const float* view_weight, int64_t D,
                                                         int64_t H, int64_t W, int64_t Hs, int64_t Ws, float* grad_ref,
                                                         float* grad_src, float* grad_weight) {
  constexpr int KV = Kc / 8;
  MeanBackwardRowAvx2Context<Kc> c;
  c.P = P;
  c.b = b;
  c.y = y;
  c.H = H;
  c.W = W;
  c.Hs = Hs;
  c.Ws = Ws;
  c.plane = D * H * W;
  c.ref = ref;
  c.depth = depth;
  c.norm = norm;
  c.mean = mean;
  c.view_weight = view_weight;
  c.s = src + b * Hs * Ws * Kc;
  c.grad_strides = grad_strides;
  c.gs = grad_src + b * Hs * Ws * Kc;
  c.grad_ref = grad_ref;
  c.grad_weight = grad_weight;
  c.inv = static_cast<float>(kSimdGroups) / static_cast<float>(Kc);
  for (int k = 0; k < KV; ++k) {  // channel vector k's groups (each group Kc / 8 channels wide)
    alignas(32) int32_t idx[8];
    for (int l = 0; l < 8; ++l) idx[l] = (8 * k + l) / (Kc / 8);
    c.spread[k] = _mm256_load_si256(reinterpret_cast<const __m256i*>(idx));
  }
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  c.grad_groups = _mm256_mullo_epi32(_mm256_set1_epi32(static_cast<int>(grad_strides.g)), lanes);
  c.planes = _mm256_mullo_epi32(_mm256_set1_epi32(static_cast<int>(c.plane)), lanes);
  for (int64_t d = 0; d < D; ++d) {
    c.at = (b * D + d) * H * W + y * W;
    c.go = (b * kSimdGroups * D + d) * H * W + y * W;
    c.grad_row = grad + grad_strides.Row(b, d, y);
    int64_t x = 0;
    for (; x + 8 <= W; x += 8) MeanBackwardEightAvx2<Kc>(c, x);
    for (; x < W; ++x) MeanBackwardVoxelAvx2<Kc>(c, x);
  }
}
#endif

__attribute__((target_clones("avx2", "default"))) void MeanBackwardRows(
    const Projection* proj, const float* ref, const float* src, const float* depth, const float* grad,
    const VolumeStrides& grad_strides, const float* norm, const float* mean, const float* view_weight, int64_t D,
    int64_t H, int64_t W, int64_t Hs, int64_t Ws, int64_t C, int64_t groups, float* grad_ref, float* grad_src,
    float* grad_weight, int64_t begin, int64_t end) {
  // The AVX2 rows where they cover C and groups and the gathers' int32 offsets reach every plane.
  const bool avx2 = UsesAvx2Rows(C, groups) && static_cast<double>(D) * H * W * kSimdGroups < 2e9 &&
                    static_cast<double>(grad_strides.g) * kSimdGroups < 2e9;
  for (int64_t row = begin; row < end; ++row) {
    const int64_t b = row / H, y = row % H;
#if defined(__x86_64__) || defined(__i386__)
    if (avx2) {
#define WTMVS_MEAN_ROW_AVX2(K)                                                                                    \
  MeanBackwardRowAvx2<K>(proj[b], b, y, ref, src, depth, grad, grad_strides, norm, mean, view_weight, D, H, W, Hs, \
                         Ws, grad_ref, grad_src, grad_weight)
      switch (C) {
        case 8: WTMVS_MEAN_ROW_AVX2(8); break;
        case 16: WTMVS_MEAN_ROW_AVX2(16); break;
        default: WTMVS_MEAN_ROW_AVX2(32);
      }
#undef WTMVS_MEAN_ROW_AVX2
      continue;
    }
#endif
    switch (C) {  // the FPN's widths at compile time
#define WTMVS_MEAN_ROW(K)                                                                                          \
  MeanBackwardRow<K>(proj[b], b, y, ref, src, depth, grad, grad_strides, norm, mean, view_weight, D, H, W, Hs, Ws, C, \
                     groups, grad_ref, grad_src, grad_weight)
      case 8: WTMVS_MEAN_ROW(8); break;
      case 16: WTMVS_MEAN_ROW(16); break;
      case 32: WTMVS_MEAN_ROW(32); break;
      default: WTMVS_MEAN_ROW(0);
#undef WTMVS_MEAN_ROW
    }
  }
}

}  // namespace

torch::Tensor GroupWiseCorrelation(const torch::Tensor& ref, const torch::Tensor& warped, int64_t groups) {
  const int64_t B = warped.size(0), C = warped.size(1), D = warped.size(2), H = warped.size(3), W = warped.size(4);
  TORCH_CHECK(C % groups == 0, "GroupWiseCorrelation: ", groups, " groups do not divide ", C, " channels");
  RECORD_FUNCTION("wtmvs::group_wise_correlation", std::vector<c10::IValue>({warped}));  // FlopCounter
  return (warped * ref.unsqueeze(2)).view({B, groups, C / groups, D, H, W}).mean(2);
}

namespace {

// Whether the kernel covers these inputs, with or without autograd.
bool KernelCovers(const torch::Tensor& ref, const torch::Tensor& src) {
  return g_fused.load() && ref.device().is_cpu() && src.device().is_cpu() && ref.scalar_type() == torch::kFloat32 &&
         src.scalar_type() == torch::kFloat32 && ref.size(1) <= 64;
}

bool NeedsGrad(const torch::Tensor& ref, const torch::Tensor& src) {
  return torch::GradMode::is_enabled() && (ref.requires_grad() || src.requires_grad());
}

}  // namespace

bool UsesFusedWarpCorrelation(const torch::Tensor& ref, const torch::Tensor& src) {
  return KernelCovers(ref, src) && !NeedsGrad(ref, src);
}

bool UsesFusedWarpCorrelationBackward(const torch::Tensor& ref, const torch::Tensor& src,
                                      const torch::Tensor& depth) {
  return KernelCovers(ref, src) && NeedsGrad(ref, src) && !depth.requires_grad() && depth.device().is_cpu();
}

void SetFusedWarpCorrelation(bool enabled) { g_fused.store(enabled); }

torch::Tensor WarpedGroupCorrelation(const torch::Tensor& ref, const torch::Tensor& src,
                                     const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                                     const torch::Tensor& depth, int64_t groups, torch::Tensor* valid) {
  CheckInputs(ref, src, groups);
  if (UsesFusedWarpCorrelationBackward(ref, src, depth)) {  // FusedKernel checks the depth
    RECORD_FUNCTION("wtmvs::warped_group_correlation", std::vector<c10::IValue>({ref, depth}));  // FlopCounter
    const torch::autograd::variable_list out = FusedWarpCorrelationFunction::apply(
        ref, src, src_proj, ref_proj, depth.to(torch::kFloat32), groups);
    if (valid) *valid = out[1];
    return out[0];
  }
  if (!UsesFusedWarpCorrelation(ref, src)) {
    return GroupWiseCorrelation(ref, HomographyWarp(src, src_proj, ref_proj, depth, valid), groups);
  }
  torch::NoGradGuard no_grad;
  RECORD_FUNCTION("wtmvs::warped_group_correlation", std::vector<c10::IValue>({ref, depth}));  // FlopCounter
  return FusedKernel(ref, src, src_proj, ref_proj, depth.to(torch::kFloat32), groups, valid);
}

void SetFusedViewAggregation(bool enabled) { g_fused_aggregation.store(enabled); }

void SetVectorisedWarpCorrelation(bool enabled) { g_simd.store(enabled); }

bool AccumulateWarpedGroupCorrelation(const torch::Tensor& ref, const torch::Tensor& src,
                                      const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                                      const torch::Tensor& depth, int64_t groups, const torch::Tensor& view_weight,
                                      torch::Tensor* numerator, torch::Tensor* denominator) {
  if (!g_fused_aggregation.load() || !UsesFusedWarpCorrelation(ref, src) || torch::GradMode::is_enabled()) {
    return false;
  }
  CheckInputs(ref, src, groups);
  CheckDepth(ref, depth);
  const int64_t B = ref.size(0), H = ref.size(2), W = ref.size(3), D = depth.size(1);
  if (!numerator->defined()) *numerator = torch::zeros({B, groups, D, H, W}, ref.options());
  if (!denominator->defined()) *denominator = torch::zeros({B, 1, D, H, W}, ref.options());
  TORCH_CHECK(numerator->is_contiguous() && numerator->sizes() == torch::IntArrayRef({B, groups, D, H, W}) &&
                  denominator->is_contiguous() && denominator->sizes() == torch::IntArrayRef({B, 1, D, H, W}),
              "AccumulateWarpedGroupCorrelation: numerator ", numerator->sizes(), " / denominator ",
              denominator->sizes(), " do not fit [B, G, D, H, W] / [B, 1, D, H, W]");
  RECORD_FUNCTION("wtmvs::warped_group_correlation", std::vector<c10::IValue>({ref, depth}));  // FlopCounter
  torch::Tensor weight;
  if (view_weight.defined()) {
    TORCH_CHECK(view_weight.numel() == B * H * W, "AccumulateWarpedGroupCorrelation: view weight ",
                view_weight.sizes(), " is not [B, 1, H, W]");
    weight = view_weight.to(torch::kFloat32).contiguous();
  }
  Sink sink;
  sink.view_weight = weight.defined() ? weight.data_ptr<float>() : nullptr;
  sink.numerator = numerator->data_ptr<float>();
  sink.denominator = denominator->data_ptr<float>();
  RunKernel(ref, src, src_proj, ref_proj, depth.to(torch::kFloat32).contiguous(), groups, sink);
  return true;
}

namespace {

// The view-weighted mean at inference: each source's weighted correlation
// summed into one numerator and denominator, then their quotient in place.
torch::Tensor MeanByAccumulation(const torch::Tensor& ref, at::TensorList srcs, at::TensorList src_projs,
                                 const torch::Tensor& ref_proj, const torch::Tensor& depth, int64_t groups,
                                 at::TensorList view_weights, double eps, torch::Tensor* norm) {
  torch::Tensor numerator, denominator;
  for (size_t i = 0; i < srcs.size(); ++i) {
    const bool done = AccumulateWarpedGroupCorrelation(ref, srcs[i], src_projs[i], ref_proj, depth, groups,
                                                       view_weights.empty() ? torch::Tensor() : view_weights[i],
                                                       &numerator, &denominator);
    TORCH_CHECK(done, "WarpedCorrelationMean: the accumulation declined source ", i);
  }
  *norm = denominator.add_(eps);
  return numerator.div_(*norm);
}

// The mean under autograd: forward as at inference, keeping the mean and its
// denominator; backward by MeanBackwardRows, one pass over each source (no
// per-source volume is kept). inputs: ref, the n sources, the n view weights
// (none: absent), the n source projections, the reference projection and the
// depths, in that order.
class WarpedCorrelationMeanFunction : public torch::autograd::Function<WarpedCorrelationMeanFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, at::TensorList inputs, int64_t num_sources,
                               bool with_weights, int64_t groups, double eps) {
    const int64_t n = num_sources;
    const at::TensorList srcs = inputs.slice(1, n);
    const at::TensorList weights = with_weights ? inputs.slice(1 + n, n) : at::TensorList();
    const int64_t p0 = 1 + (with_weights ? 2 : 1) * n;
    const at::TensorList src_projs = inputs.slice(p0, n);
    const torch::Tensor& ref_proj = inputs[p0 + n];
    const torch::Tensor& depth = inputs[p0 + n + 1];
    torch::Tensor norm;
    torch::Tensor mean;
    {
      torch::NoGradGuard no_grad;
      mean = MeanByAccumulation(inputs[0], srcs, src_projs, ref_proj, depth, groups, weights, eps, &norm);
    }
    std::vector<torch::Tensor> saved(inputs.begin(), inputs.end());
    saved.push_back(mean);
    saved.push_back(norm);
    ctx->save_for_backward(saved);
    ctx->saved_data["num_sources"] = n;
    ctx->saved_data["with_weights"] = with_weights;
    ctx->saved_data["groups"] = groups;
    return mean;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list s = ctx->get_saved_variables();
    const int64_t n = ctx->saved_data["num_sources"].toInt(), groups = ctx->saved_data["groups"].toInt();
    const bool with_weights = ctx->saved_data["with_weights"].toBool();
    const int64_t p0 = 1 + (with_weights ? 2 : 1) * n;
    const int64_t num_inputs = p0 + n + 2;
    const torch::Tensor& ref = s[0];
    const torch::Tensor& ref_proj = s[p0 + n];
    const torch::Tensor depth = s[p0 + n + 1].to(torch::kFloat32).contiguous();
    const torch::Tensor mean = s[num_inputs].contiguous(), norm = s[num_inputs + 1].contiguous();
    torch::Tensor grad = grads[0].to(torch::kFloat32);
    if (!grad.is_contiguous() && !grad.is_contiguous(at::MemoryFormat::ChannelsLast3d)) grad = grad.contiguous();
    const VolumeStrides grad_strides{grad.stride(0), grad.stride(1), grad.stride(2), grad.stride(3), grad.stride(4)};
    const int64_t B = ref.size(0), C = ref.size(1), H = ref.size(2), W = ref.size(3), D = depth.size(1);
    const torch::Tensor ref_last = ref.permute({0, 2, 3, 1}).contiguous();  // [B, H, W, C]
    torch::Tensor grad_ref = torch::zeros({B, H, W, C}, ref_last.options());
    torch::autograd::variable_list out(num_inputs + 4);  // num_sources, with_weights, groups, eps: none
    for (int64_t i = 0; i < n; ++i) {
      const torch::Tensor& src = s[1 + i];
      const int64_t Hs = src.size(2), Ws = src.size(3);
      const std::vector<Projection> proj = Projections(s[p0 + i], ref_proj);
      const torch::Tensor src_last = src.permute({0, 2, 3, 1}).contiguous();  // [B, Hs, Ws, C]
      torch::Tensor weight, grad_weight;
      if (with_weights) {
        weight = s[1 + n + i].to(torch::kFloat32).contiguous();
        grad_weight = torch::zeros({B, H, W}, ref_last.options());
      }
      torch::Tensor grad_src = torch::zeros({ParallelChunkThreads(), B, Hs, Ws, C}, src_last.options());
      ParallelForChunks(B * H, [&](int64_t t, int64_t begin, int64_t end) {
        MeanBackwardRows(proj.data(), ref_last.data_ptr<float>(), src_last.data_ptr<float>(), depth.data_ptr<float>(),
                         grad.data_ptr<float>(), grad_strides, norm.data_ptr<float>(), mean.data_ptr<float>(),
                         weight.defined() ? weight.data_ptr<float>() : nullptr, D, H, W, Hs, Ws, C, groups,
                         grad_ref.data_ptr<float>(), grad_src.data_ptr<float>() + t * B * Hs * Ws * C,
                         grad_weight.defined() ? grad_weight.data_ptr<float>() : nullptr, begin, end);
      });
      out[1 + i] = grad_src.sum(0).permute({0, 3, 1, 2}).contiguous();
      if (with_weights) out[1 + n + i] = grad_weight.view(s[1 + n + i].sizes()).to(s[1 + n + i].scalar_type());
    }
    out[0] = grad_ref.permute({0, 3, 1, 2}).contiguous();
    return out;
  }
};

}  // namespace

torch::Tensor WarpedCorrelationMean(const torch::Tensor& ref, const std::vector<torch::Tensor>& srcs,
                                    const std::vector<torch::Tensor>& src_projs, const torch::Tensor& ref_proj,
                                    const torch::Tensor& depth, int64_t groups,
                                    const std::vector<torch::Tensor>& view_weights, double eps) {
  TORCH_CHECK(!srcs.empty() && srcs.size() == src_projs.size() &&
                  (view_weights.empty() || view_weights.size() == srcs.size()),
              "WarpedCorrelationMean needs matching sources, cameras and view weights");
  if (!g_fused_aggregation.load() || depth.requires_grad() || !depth.device().is_cpu()) return torch::Tensor();
  for (const torch::Tensor& src : srcs) {
    if (!KernelCovers(ref, src)) return torch::Tensor();
  }
  for (const torch::Tensor& w : view_weights) {
    if (!w.device().is_cpu()) return torch::Tensor();
  }
  const bool grad = torch::GradMode::is_enabled() &&
                    (ref.requires_grad() || std::any_of(srcs.begin(), srcs.end(), [](const torch::Tensor& t) {
                       return t.requires_grad();
                     }) || std::any_of(view_weights.begin(), view_weights.end(), [](const torch::Tensor& t) {
                       return t.requires_grad();
                     }));
  if (!grad) {
    torch::NoGradGuard no_grad;
    torch::Tensor norm;
    return MeanByAccumulation(ref, srcs, src_projs, ref_proj, depth, groups, view_weights, eps, &norm);
  }
  CheckInputs(ref, srcs[0], groups);
  CheckDepth(ref, depth);
  std::vector<torch::Tensor> inputs = {ref};
  inputs.insert(inputs.end(), srcs.begin(), srcs.end());
  inputs.insert(inputs.end(), view_weights.begin(), view_weights.end());
  inputs.insert(inputs.end(), src_projs.begin(), src_projs.end());
  inputs.push_back(ref_proj);
  inputs.push_back(depth.to(torch::kFloat32));
  RECORD_FUNCTION("wtmvs::warped_group_correlation", std::vector<c10::IValue>({ref, depth}));  // FlopCounter
  return WarpedCorrelationMeanFunction::apply(at::TensorList(inputs), static_cast<int64_t>(srcs.size()),
                                              !view_weights.empty(), groups, eps);
}

}  // namespace wtmvs::model
