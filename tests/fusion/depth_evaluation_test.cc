#include "fusion/depth_evaluation.h"

#include <gtest/gtest.h>

namespace wtmvs::fusion {
namespace {

TEST(DepthEvaluation, HandComputedErrors) {
  bridge::Mat gt(2, 2, 1, 0.f), est(2, 2, 1, 0.f);
  gt.At(0, 0) = 10;
  gt.At(0, 1) = 10;
  gt.At(1, 0) = 20;  // (1, 1) has no GT
  est.At(0, 0) = 10.04f;  // 0.4 % of the range 10
  est.At(0, 1) = 11;      // 10 %
  est.At(1, 1) = 5;       // no GT: ignored; (1, 0) has no estimate
  const DepthErrors e = CompareDepth(est, gt, 10, 20);
  EXPECT_EQ(e.num_gt, 3);
  EXPECT_EQ(e.num_compared, 2);
  EXPECT_NEAR(e.coverage, 2.0 / 3, 1e-12);
  EXPECT_NEAR(e.abs_rel, (0.004 + 0.1) / 2, 1e-6);
  EXPECT_NEAR(e.mae_over_range, (0.004 + 0.1) / 2, 1e-6);
  EXPECT_NEAR(e.within_05, 0.5, 1e-12);
  EXPECT_NEAR(e.within_2, 0.5, 1e-12);
  const DepthErrors m = MeanErrors({e, e});
  EXPECT_EQ(m.num_compared, 4);
  EXPECT_NEAR(m.abs_rel, e.abs_rel, 1e-12);
}

TEST(DepthEvaluation, SmallerEstimatesSampleTheGtAtScaledPixels) {
  bridge::Mat gt(4, 4, 1, 0.f);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) gt.At(r, c) = 1 + c;
  bridge::Mat est(2, 2, 1, 0.f);
  est.At(0, 1) = 3;  // pixel 1 of the half map is GT pixel 2
  EXPECT_NEAR(CompareDepth(est, gt, 1, 4).within_05, 1.0, 1e-12);
}

}  // namespace
}  // namespace wtmvs::fusion
