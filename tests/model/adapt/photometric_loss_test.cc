#include "model/adapt/photometric_loss.h"

#include <gtest/gtest.h>

#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

TEST(Ssim, OneForIdenticalImagesLowerForDifferentOnes) {
  torch::manual_seed(0);
  const torch::Tensor x = torch::rand({1, 3, 16, 20});
  EXPECT_NEAR(Ssim(x, x).min().item<double>(), 1.0, 1e-4);
  EXPECT_LT(Ssim(x, torch::rand({1, 3, 16, 20})).mean().item<double>(), 0.5);
}

// The rendered views agree through the true depth: the loss is smallest
// there and grows with a depth error either way.
TEST(PhotometricLoss, SmallestAtTheTrueDepth) {
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 64, 80);
  const torch::Tensor gt = b.depth.select(1, 0);
  const torch::Tensor valid = torch::where(gt > 0, gt, gt.max());  // empty pixels: the far end
  auto loss = [&](double scale) { return PhotometricLoss(valid * scale, b.images, b.K, b.E).loss.item<double>(); };
  const double exact = loss(1.0);
  EXPECT_LT(exact, 0.08);
  EXPECT_GT(loss(1.03), exact * 1.5);
  EXPECT_GT(loss(0.97), exact * 1.5);
  const PhotometricTerms terms = PhotometricLoss(valid, b.images, b.K, b.E);
  EXPECT_GT(terms.seen.mean().item<double>(), 0.8);
  EXPECT_TRUE(torch::isfinite(terms.error).all().item<bool>());
}

TEST(PhotometricLoss, PixelsNoSourceSeesDoNotCount) {
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(2, 32, 48);
  // Behind the source camera: no source sees any pixel.
  const PhotometricTerms terms =
      PhotometricLoss(torch::full({1, 32, 48}, -1.f), b.images, b.K, b.E);
  EXPECT_EQ(terms.seen.sum().item<double>(), 0);
  EXPECT_EQ(terms.loss.item<double>(), 0);
}

TEST(EdgeAwareSmoothness, ZeroForPlanesOfConstantDepthAndScaleFree) {
  torch::manual_seed(0);
  const torch::Tensor image = torch::rand({1, 3, 16, 20});
  EXPECT_EQ(EdgeAwareSmoothness(torch::full({1, 16, 20}, 3.f), image).item<double>(), 0);
  const torch::Tensor depth = 1 + torch::rand({1, 16, 20});
  const double s = EdgeAwareSmoothness(depth, image).item<double>();
  EXPECT_GT(s, 0);
  EXPECT_NEAR(EdgeAwareSmoothness(depth * 10, image).item<double>(), s, 1e-5);
}

}  // namespace
}  // namespace wtmvs::model
