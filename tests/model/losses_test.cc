#include "model/losses.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "model/functional/warping.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

TEST(CrossEntropyLoss, EqualsAHandComputation) {
  // 2 pixels, 3 hypotheses at 1, 2, 3; GT 2.2 -> index 1, GT 2.9 -> index 2.
  const torch::Tensor prob = torch::tensor({0.2f, 0.1f, 0.5f, 0.3f, 0.3f, 0.6f}).view({1, 3, 1, 2});
  const torch::Tensor hyp = torch::tensor({1.f, 1.f, 2.f, 2.f, 3.f, 3.f}).view({1, 3, 1, 2});
  const torch::Tensor gt = torch::tensor({2.2f, 2.9f}).view({1, 1, 2});
  const double expected = -(std::log(0.5 + 1e-6) + std::log(0.6 + 1e-6)) / 2;
  EXPECT_NEAR(CrossEntropyLoss(prob, hyp, gt, torch::ones({1, 1, 2})).item<double>(), expected, 1e-6);
  const torch::Tensor mask = torch::tensor({1.f, 0.f}).view({1, 1, 2});
  EXPECT_NEAR(CrossEntropyLoss(prob, hyp, gt, mask).item<double>(), -std::log(0.5 + 1e-6), 1e-6);
}

TEST(GeoLoss, ZeroForConsistentGroundTruthGrowingWithPerturbation) {
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 48, 64);
  const torch::Tensor projs = ProjectionMatrix(b.K[0], b.E[0]).unsqueeze(0);  // [1, 3, 4, 4]
  const torch::Tensor gt = b.depth;
  const torch::Tensor mask = (gt > 0).to(torch::kFloat32);
  auto geo = [&](const torch::Tensor& depth, GeoPixelSet set) {
    return GeoLoss(depth, projs.select(1, 0), projs.slice(1, 1), gt.slice(1, 1), mask.slice(1, 1), mask.select(1, 0),
                   3, 0.1, 100, set)
        .item<double>();
  };
  const double exact = geo(gt.select(1, 0), GeoPixelSet::kIntersection);
  const double small = geo(gt.select(1, 0) * 1.01, GeoPixelSet::kIntersection);
  const double large = geo(gt.select(1, 0) * 1.05, GeoPixelSet::kUnion);
  EXPECT_LT(exact, 0.1);  // bilinear sampling of the source GT at depth edges
  EXPECT_GT(small, exact + 0.2);
  EXPECT_GT(large, small);
}

// True for the bias of a regularizer's last layer, which feeds the softmax over depth hypotheses.
bool IsShiftBeforeDepthSoftmax(const std::string& name) {
  const std::string suffix = ".prob.bias";
  return name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

TEST(WtMvsNetLoss, OneBackwardStepReachesEveryParameter) {
  WtMvsNetOptions options = WtMvsNetOptions::Tiny();
  WtMvsNet net(options);
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 32, 48);
  const WtMvsNetOutput out = net->forward(b.images, b.K, b.E, b.depth_min, b.depth_max);
  const LossTerms loss = WtMvsNetLoss(out, b.depth, b.K, b.E, LossOptions());
  ASSERT_EQ(loss.ce.size(), 3u);
  ASSERT_EQ(loss.geo.size(), 3u);
  EXPECT_TRUE(std::isfinite(loss.total.item<double>()));
  loss.total.backward();
  for (const auto& p : net->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << p.key();
    const double grad_sum = p.value().grad().abs().sum().item<double>();
    if (IsShiftBeforeDepthSoftmax(p.key())) {
      // The probability head's bias adds one constant to every hypothesis; the softmax over depth
      // cancels it, so its gradient is zero up to rounding (exactly 0 on some CPUs).
      EXPECT_LT(grad_sum, 1e-3) << p.key();
    } else {
      EXPECT_GT(grad_sum, 0) << p.key();
    }
  }
}

}  // namespace
}  // namespace wtmvs::model
