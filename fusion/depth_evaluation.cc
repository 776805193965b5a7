#include "fusion/depth_evaluation.h"

#include <cmath>

#include "colmap_bridge/errors.h"

namespace wtmvs::fusion {

DepthErrors CompareDepth(const bridge::Mat& estimate, const bridge::Mat& gt, double depth_min, double depth_max) {
  bridge::CheckOption(depth_max > depth_min, "CompareDepth: empty depth range");
  const double range = depth_max - depth_min;
  DepthErrors e;
  double sum_rel = 0, sum_abs = 0;
  long long w05 = 0, w1 = 0, w2 = 0;
  for (int r = 0; r < estimate.height; ++r) {
    for (int c = 0; c < estimate.width; ++c) {
      const double g = SampleScaled(gt, estimate.width, estimate.height, r, c);
      if (!(g > 0)) continue;
      ++e.num_gt;
      const double d = estimate.At(r, c);
      if (!(d > 0)) continue;
      ++e.num_compared;
      const double err = std::abs(d - g);
      sum_rel += err / g;
      sum_abs += err / range;
      w05 += err <= 0.005 * range;
      w1 += err <= 0.01 * range;
      w2 += err <= 0.02 * range;
    }
  }
  if (e.num_gt > 0) e.coverage = static_cast<double>(e.num_compared) / e.num_gt;
  if (e.num_compared > 0) {
    const double n = static_cast<double>(e.num_compared);
    e.abs_rel = sum_rel / n;
    e.mae_over_range = sum_abs / n;
    e.within_05 = w05 / n;
    e.within_1 = w1 / n;
    e.within_2 = w2 / n;
  }
  return e;
}

DepthErrors MeanErrors(const std::vector<DepthErrors>& errors) {
  DepthErrors m;
  for (const auto& e : errors) {
    m.num_gt += e.num_gt;
    m.num_compared += e.num_compared;
    const double n = static_cast<double>(e.num_compared);
    m.abs_rel += e.abs_rel * n;
    m.mae_over_range += e.mae_over_range * n;
    m.within_05 += e.within_05 * n;
    m.within_1 += e.within_1 * n;
    m.within_2 += e.within_2 * n;
  }
  if (m.num_gt > 0) m.coverage = static_cast<double>(m.num_compared) / m.num_gt;
  if (m.num_compared > 0) {
    const double n = static_cast<double>(m.num_compared);
    m.abs_rel /= n;
    m.mae_over_range /= n;
    m.within_05 /= n;
    m.within_1 /= n;
    m.within_2 /= n;
  }
  return m;
}

}  // namespace wtmvs::fusion
