// Depth maps against ground-truth depth maps: coverage, absolute relative
// error and errors relative to the image's depth range.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "colmap_bridge/mat_io.h"

namespace wtmvs::fusion {

struct DepthErrors {
  long long num_gt = 0;        // pixels with GT > 0
  long long num_compared = 0;  // ... that also have an estimate > 0
  double coverage = 0;         // num_compared / num_gt
  double abs_rel = 0;          // mean |d - g| / g
  double mae_over_range = 0;   // mean |d - g| / (depth_max - depth_min)
  double within_05 = 0;        // share of compared pixels with |d - g| <= 0.5 % of the range
  double within_1 = 0;
  double within_2 = 0;
};

// The value of `map` for pixel (row, col) of a width x height grid: the
// nearest pixel after scaling by map size / grid size (stereo_fusion's
// convention for maps and images of different sizes).
inline float SampleScaled(const bridge::Mat& map, int width, int height, int row, int col) {
  const int r = std::min(map.height - 1, static_cast<int>(std::lround(row * (static_cast<double>(map.height) / height))));
  const int c = std::min(map.width - 1, static_cast<int>(std::lround(col * (static_cast<double>(map.width) / width))));
  return map.At(r, c);
}

// `estimate` may be smaller than `gt` (it is compared at the estimate's
// pixel centres, GT sampled at the nearest pixel after scaling by
// gt size / estimate size, the stereo_fusion convention).
DepthErrors CompareDepth(const bridge::Mat& estimate, const bridge::Mat& gt, double depth_min, double depth_max);

// Pixel-weighted mean over images.
DepthErrors MeanErrors(const std::vector<DepthErrors>& errors);

}  // namespace wtmvs::fusion
