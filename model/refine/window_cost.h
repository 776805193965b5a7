// The photometric cost of one plane in one source image: the zero-mean NCC
// of the reference's window against the source sampled (bilinearly) through
// the plane's homography, as 1 - NCC in [0, 2]. The inner loop of the
// photometric refinement (model/refine/patch_match_refinement.h), vectorised
// per CPU at load time (AVX-512, AVX2 or the baseline).
#pragma once

#include <vector>

namespace wtmvs::model {

// The cost of a window that cannot be matched.
constexpr float kNoMatchCost = 2.0f;

// The taps of a (2 radius + 1)^2 window every `step` pixels along each axis
// (the outermost at radius / step * step), padded with zero-weight taps at
// the centre to a multiple of the vector width.
struct WindowLayout {
  WindowLayout(int radius, int step);
  int reach = 0;       // the largest |offset|
  int num_taps = 0;    // the window's taps
  int num_padded = 0;  // num_taps rounded up to a multiple of 8
  std::vector<float> dx, dy, weight;  // [num_padded]: offsets and 1 (a tap) or 0 (padding)
};

// A row-major grey image; width and height >= 2. `quads` (optional,
// BilinearQuads of the same image) lets WindowCost load each sample's 2x2
// pixels at once on CPUs with AVX2 (bitwise the same costs, fewer loads).
struct GreyImage {
  const float* data = nullptr;
  int width = 0;
  int height = 0;
  const float* quads = nullptr;
};

// [height * width * 4]: per pixel (r, c) with r < height - 1 and c < width - 1
// its 2x2 block (r, c), (r, c + 1), (r + 1, c), (r + 1, c + 1); 0 elsewhere.
std::vector<float> BilinearQuads(const float* data, int width, int height);

// 1 - NCC of the reference window `ref` ([layout.num_padded]: the
// reference's grey values at the taps minus their mean, over their standard
// deviation; 0 in the padding) against `source` at the homography `h`
// (row-major 3x3) of the taps (cx + dx, cy + dy, 1), clamped to the image.
// kNoMatchCost where a tap lies behind the source camera, the centre falls
// outside the source, or the source window's variance is below `min_variance`.
//
// `weights` ([layout.num_padded], summing to `total_weight`; nullptr: the
// layout's 0/1) makes it the weighted NCC (COLMAP's bilateral NCC): `ref` is
// then w_k (r_k - mean_w) / stddev_w with the weighted mean and deviation
// of the reference, and the source's mean and variance are weighted alike.
float WindowCost(const WindowLayout& layout, const float* ref, const GreyImage& source, const double h[9], double cx,
                 double cy, float min_variance, const float* weights = nullptr, float total_weight = 0);

}  // namespace wtmvs::model
