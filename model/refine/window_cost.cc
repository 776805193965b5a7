#include "model/refine/window_cost.h"

#include <algorithm>
#include <cmath>

namespace wtmvs::model {

namespace {

constexpr int kLanes = 8;

struct WindowSums {
  float s = 0, ss = 0, rs = 0;  // sum of source values, of their squares, of reference x source
};

// The source's bilinear samples at the taps, accumulated in kLanes
// independent partial sums (so that the loop vectorises without reordering
// one sum's additions). (x0, y0, z0): the homography of the window's centre;
// every tap's z is positive (the caller checks).
__attribute__((target_clones("avx512f", "avx2", "default"))) WindowSums SampleWindow(
    const float* dx, const float* dy, const float* weight, const float* ref, int num_padded, const float* img,
    int width, int height, const float* h, float x0, float y0, float z0) {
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
  WindowSums sums;
  for (int j = 0; j < kLanes; ++j) {
    sums.s += acc_s[j];
    sums.ss += acc_ss[j];
    sums.rs += acc_rs[j];
  }
  return sums;
}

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
  const WindowSums sums =
      SampleWindow(layout.dx.data(), layout.dy.data(), weights != nullptr ? weights : layout.weight.data(), ref,
                   layout.num_padded, source.data,
                   source.width, source.height, hf, static_cast<float>(x0), static_cast<float>(y0),
                   static_cast<float>(z0));
  const double n = weights != nullptr ? total_weight : layout.num_taps;
  const double mean = sums.s / n;
  const double variance = sums.ss / n - mean * mean;
  if (!(variance >= min_variance) || !(variance > 0)) return kNoMatchCost;
  // The reference taps have zero (weighted) mean: sum ref (s - mean) = sum ref s.
  const double ncc = sums.rs / (n * std::sqrt(variance));
  return static_cast<float>(1.0 - std::clamp(ncc, -1.0, 1.0));
}

}  // namespace wtmvs::model
