#include "model/refine/window_cost.h"

#include <algorithm>
#include <cmath>

#include "model/functional/cpu_features.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace wtmvs::model {

namespace {

constexpr int kLanes = 8;

struct WindowSums {
  float s = 0, ss = 0, rs = 0;  // sum of source values, of their squares, of reference x source
};

// The kLanes partial sums of each kind, added up lane by lane.
WindowSums SumLanes(const float* s, const float* ss, const float* rs) {
  WindowSums sums;
  for (int j = 0; j < kLanes; ++j) {
    sums.s += s[j];
    sums.ss += ss[j];
    sums.rs += rs[j];
  }
  return sums;
}

// The source's bilinear samples at the taps, accumulated in kLanes
// independent partial sums (so that the loop vectorises without reordering
// one sum's additions). (x0, y0, z0): the homography of the window's centre;
// every tap's z is positive (the caller checks). The portable loop: the
// compiler vectorises its arithmetic but loads each of a tap's 4 pixels on
// its own.
WindowSums SampleWindow(const float* dx, const float* dy, const float* weight, const float* ref, int num_padded,
                        const float* img, int width, int height, const float* h, float x0, float y0, float z0) {
  const float max_u = static_cast<float>(width - 1), max_v = static_cast<float>(height - 1);
  float acc_s[kLanes] = {}, acc_ss[kLanes] = {}, acc_rs[kLanes] = {};
  for (int k = 0; k < num_padded; k += kLanes) {
    for (int j = 0; j < kLanes; ++j) {
      const float ox = dx[k + j], oy = dy[k + j];
      const float inv = 1.f / (z0 + h[6] * ox + h[7] * oy);
      // max(0, NaN) is 0: a sample never leaves the image.
      const float u = std::min(std::max(0.f, (x0 + h[0] * ox + h[1] * oy) * inv), max_u);
      const float v = std::min(std::max(0.f, (y0 + h[3] * ox + h[4] * oy) * inv), max_v);
      const int iu = std::min(static_cast<int>(u), width - 2), iv = std::min(static_cast<int>(v), height - 2);
      const float fu = u - static_cast<float>(iu), fv = v - static_cast<float>(iv);
      const int i = iv * width + iu;
      const float top = img[i] + fu * (img[i + 1] - img[i]);
      const float bottom = img[i + width] + fu * (img[i + width + 1] - img[i + width]);
      const float s = top + fv * (bottom - top);
      acc_s[j] += weight[k + j] * s;
      acc_ss[j] += weight[k + j] * s * s;
      acc_rs[j] += ref[k + j] * s;
    }
  }
  return SumLanes(acc_s, acc_ss, acc_rs);
}

#if defined(__x86_64__) || defined(__i386__)
// SampleWindow on AVX2 with the image's 2x2 blocks (BilinearQuads): one
// 16-byte load a tap and a transpose instead of four scalar loads; the same
// operations in the same order (no FMA), so the sums are bitwise the
// portable loop's.
__attribute__((target("avx2"))) WindowSums SampleWindowQuadsAvx2(const float* dx, const float* dy, const float* weight,
                                                                 const float* ref, int num_padded, const float* quads,
                                                                 int width, int height, const float* h, float x0,
                                                                 float y0, float z0) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.f);
  const __m256 max_u = _mm256_set1_ps(static_cast<float>(width - 1));
  const __m256 max_v = _mm256_set1_ps(static_cast<float>(height - 1));
  const __m256i max_iu = _mm256_set1_epi32(width - 2), max_iv = _mm256_set1_epi32(height - 2);
  const __m256i row = _mm256_set1_epi32(width);
  const __m256 h0 = _mm256_set1_ps(h[0]), h1 = _mm256_set1_ps(h[1]), h3 = _mm256_set1_ps(h[3]);
  const __m256 h4 = _mm256_set1_ps(h[4]), h6 = _mm256_set1_ps(h[6]), h7 = _mm256_set1_ps(h[7]);
  const __m256 vx0 = _mm256_set1_ps(x0), vy0 = _mm256_set1_ps(y0), vz0 = _mm256_set1_ps(z0);
  __m256 acc_s = zero, acc_ss = zero, acc_rs = zero;
  // Per chunk of taps, first every tap's sample position, then the loads and
  // sums: the loads of one group of 8 do not wait on the division and
  // conversions of the same group (the chain that bounds a one-pass loop).
  constexpr int kChunk = 64;
  alignas(32) int index[kChunk];
  alignas(32) float frac_u[kChunk], frac_v[kChunk];
  for (int k0 = 0; k0 < num_padded; k0 += kChunk) {
    const int chunk = std::min(kChunk, num_padded - k0);
    for (int k = 0; k < chunk; k += kLanes) {
      const __m256 ox = _mm256_loadu_ps(dx + k0 + k), oy = _mm256_loadu_ps(dy + k0 + k);
      const __m256 inv =
          _mm256_div_ps(one, _mm256_add_ps(_mm256_add_ps(vz0, _mm256_mul_ps(h6, ox)), _mm256_mul_ps(h7, oy)));
      // max_ps(NaN, 0) is 0, as the portable loop's std::max(0, NaN).
      const __m256 u = _mm256_min_ps(
          _mm256_max_ps(
              _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(vx0, _mm256_mul_ps(h0, ox)), _mm256_mul_ps(h1, oy)), inv), zero),
          max_u);
      const __m256 v = _mm256_min_ps(
          _mm256_max_ps(
              _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(vy0, _mm256_mul_ps(h3, ox)), _mm256_mul_ps(h4, oy)), inv), zero),
          max_v);
      const __m256i iu = _mm256_min_epi32(_mm256_cvttps_epi32(u), max_iu);
      const __m256i iv = _mm256_min_epi32(_mm256_cvttps_epi32(v), max_iv);
      _mm256_store_ps(frac_u + k, _mm256_sub_ps(u, _mm256_cvtepi32_ps(iu)));
      _mm256_store_ps(frac_v + k, _mm256_sub_ps(v, _mm256_cvtepi32_ps(iv)));
      _mm256_store_si256(reinterpret_cast<__m256i*>(index + k), _mm256_add_epi32(_mm256_mullo_epi32(iv, row), iu));
    }
    for (int k = 0; k < chunk; k += kLanes) {
      auto quad = [&](int j) { return _mm_loadu_ps(quads + 4 * static_cast<size_t>(index[k + j])); };
      // Taps 0-3 in the low half, 4-7 in the high one; then a 4x4 transpose per half.
      const __m256 a = _mm256_insertf128_ps(_mm256_castps128_ps256(quad(0)), quad(4), 1);
      const __m256 b = _mm256_insertf128_ps(_mm256_castps128_ps256(quad(1)), quad(5), 1);
      const __m256 c = _mm256_insertf128_ps(_mm256_castps128_ps256(quad(2)), quad(6), 1);
      const __m256 d = _mm256_insertf128_ps(_mm256_castps128_ps256(quad(3)), quad(7), 1);
      const __m256 ab_lo = _mm256_unpacklo_ps(a, b), ab_hi = _mm256_unpackhi_ps(a, b);
      const __m256 cd_lo = _mm256_unpacklo_ps(c, d), cd_hi = _mm256_unpackhi_ps(c, d);
      const __m256 p00 = _mm256_shuffle_ps(ab_lo, cd_lo, 0x44), p01 = _mm256_shuffle_ps(ab_lo, cd_lo, 0xEE);
      const __m256 p10 = _mm256_shuffle_ps(ab_hi, cd_hi, 0x44), p11 = _mm256_shuffle_ps(ab_hi, cd_hi, 0xEE);
      const __m256 fu = _mm256_load_ps(frac_u + k), fv = _mm256_load_ps(frac_v + k);
      const __m256 top = _mm256_add_ps(p00, _mm256_mul_ps(fu, _mm256_sub_ps(p01, p00)));
      const __m256 bottom = _mm256_add_ps(p10, _mm256_mul_ps(fu, _mm256_sub_ps(p11, p10)));
      const __m256 s = _mm256_add_ps(top, _mm256_mul_ps(fv, _mm256_sub_ps(bottom, top)));
      const __m256 ws = _mm256_mul_ps(_mm256_loadu_ps(weight + k0 + k), s);
      acc_s = _mm256_add_ps(acc_s, ws);
      acc_ss = _mm256_add_ps(acc_ss, _mm256_mul_ps(ws, s));
      acc_rs = _mm256_add_ps(acc_rs, _mm256_mul_ps(_mm256_loadu_ps(ref + k0 + k), s));
    }
  }
  alignas(32) float lanes_s[kLanes], lanes_ss[kLanes], lanes_rs[kLanes];
  _mm256_store_ps(lanes_s, acc_s);
  _mm256_store_ps(lanes_ss, acc_ss);
  _mm256_store_ps(lanes_rs, acc_rs);
  return SumLanes(lanes_s, lanes_ss, lanes_rs);
}

#endif

}  // namespace

WindowLayout::WindowLayout(int radius, int step) {
  reach = radius / step * step;
  for (int oy = -reach; oy <= reach; oy += step) {
    for (int ox = -reach; ox <= reach; ox += step) {
      dx.push_back(static_cast<float>(ox));
      dy.push_back(static_cast<float>(oy));
      weight.push_back(1.f);
    }
  }
  num_taps = static_cast<int>(dx.size());
  num_padded = (num_taps + kLanes - 1) / kLanes * kLanes;
  dx.resize(num_padded, 0.f);
  dy.resize(num_padded, 0.f);
  weight.resize(num_padded, 0.f);
}

std::vector<float> BilinearQuads(const float* data, int width, int height) {
  std::vector<float> quads(4 * static_cast<size_t>(width) * height, 0.f);
  for (int r = 0; r + 1 < height; ++r) {
    for (int c = 0; c + 1 < width; ++c) {
      const size_t i = static_cast<size_t>(r) * width + c;
      float* q = &quads[4 * i];
      q[0] = data[i];
      q[1] = data[i + 1];
      q[2] = data[i + width];
      q[3] = data[i + width + 1];
    }
  }
  return quads;
}

float WindowCost(const WindowLayout& layout, const float* ref, const GreyImage& source, const double h[9], double cx,
                 double cy, float min_variance, const float* weights, float total_weight) {
  const double x0 = h[0] * cx + h[1] * cy + h[2];
  const double y0 = h[3] * cx + h[4] * cy + h[5];
  const double z0 = h[6] * cx + h[7] * cy + h[8];
  // z is affine in the offsets: least at a corner of the window.
  const double z_min = z0 - (std::abs(h[6]) + std::abs(h[7])) * layout.reach;
  if (!(z0 > 0) || !(z_min > 1e-6 * z0)) return kNoMatchCost;
  const double u = x0 / z0, v = y0 / z0;
  if (!(u >= 0 && u <= source.width - 1 && v >= 0 && v <= source.height - 1)) return kNoMatchCost;
  float hf[9];
  for (int k = 0; k < 9; ++k) hf[k] = static_cast<float>(h[k]);
  const float* tap_weights = weights != nullptr ? weights : layout.weight.data();
  const float fx0 = static_cast<float>(x0), fy0 = static_cast<float>(y0), fz0 = static_cast<float>(z0);
#if defined(__x86_64__) || defined(__i386__)
  const WindowSums sums =
      source.quads != nullptr && CpuHasAvx2()
          ? SampleWindowQuadsAvx2(layout.dx.data(), layout.dy.data(), tap_weights, ref, layout.num_padded,
                                  source.quads, source.width, source.height, hf, fx0, fy0, fz0)
          : SampleWindow(layout.dx.data(), layout.dy.data(), tap_weights, ref, layout.num_padded, source.data,
                         source.width, source.height, hf, fx0, fy0, fz0);
#else
  const WindowSums sums = SampleWindow(layout.dx.data(), layout.dy.data(), tap_weights, ref, layout.num_padded,
                                       source.data, source.width, source.height, hf, fx0, fy0, fz0);
#endif
  const double n = weights != nullptr ? total_weight : layout.num_taps;
  const double mean = sums.s / n;
  const double variance = sums.ss / n - mean * mean;
  if (!(variance >= min_variance) || !(variance > 0)) return kNoMatchCost;
  // The reference taps have zero (weighted) mean: sum ref (s - mean) = sum ref s.
  const double ncc = sums.rs / (n * std::sqrt(variance));
  return static_cast<float>(1.0 - std::clamp(ncc, -1.0, 1.0));
}

}  // namespace wtmvs::model
