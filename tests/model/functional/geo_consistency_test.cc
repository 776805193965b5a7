#include "model/functional/geo_consistency.h"

#include <string>

#include <gtest/gtest.h>

#include "model/functional/warping.h"
#include "model/losses.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// The reference's depth perturbed (1 % up, a ripple, a patch pushed far)
// so that each of the set's rules decides somewhere, and the sources'
// ground truth, its mask with a hole, the reference's mask with a band off.
struct GeoInputs {
  torch::Tensor depth, ref_proj, src_projs, src_gt, src_mask, ref_mask;
};

GeoInputs MakeInputs(torch::ScalarType dtype) {
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 48, 64);
  const torch::Tensor projs = ProjectionMatrix(b.K[0], b.E[0]).unsqueeze(0);  // [1, 3, 4, 4]
  GeoInputs in;
  const torch::Tensor gt = b.depth;
  torch::Tensor mask = (gt > 0).to(torch::kFloat32);
  mask.slice(2, 20, 26).slice(3, 30, 40).select(1, 1).zero_();  // a hole in source 1's mask
  torch::Tensor ref_mask = mask.select(1, 0).clone();
  ref_mask.slice(1, 0, 8).zero_();
  torch::manual_seed(7);
  torch::Tensor depth = gt.select(1, 0) * 1.01 + 0.02 * torch::sin(torch::arange(64).to(torch::kFloat32) / 3) +
                        0.01 * torch::randn({1, 48, 64});
  depth.slice(1, 30, 40).slice(2, 10, 20).mul_(1.5);
  in.depth = depth.to(dtype).requires_grad_(true);
  in.ref_proj = projs.select(1, 0).to(dtype);
  in.src_projs = projs.slice(1, 1).to(dtype);
  in.src_gt = gt.slice(1, 1).to(dtype);
  in.src_mask = mask.slice(1, 1).to(dtype);
  in.ref_mask = ref_mask.to(dtype);
  return in;
}

// The loss and its gradient by depth, fused or composed from ATen's operators.
std::pair<double, torch::Tensor> LossAndGradient(const GeoInputs& in, bool fused, GeoPixelSet set) {
  SetFusedGeoLoss(fused);
  const torch::Tensor depth = in.depth.detach().clone().requires_grad_(true);
  // The fused side is the fused pass (had it declined, both sides were ATen's).
  EXPECT_EQ(FusedGeoLoss(depth, in.ref_proj, in.src_projs, in.src_gt, in.src_mask, in.ref_mask, 3, 0.01, 100, set)
                .defined(),
            fused);
  const torch::Tensor loss =
      GeoLoss(depth, in.ref_proj, in.src_projs, in.src_gt, in.src_mask, in.ref_mask, 3, 0.01, 100, set);
  SetFusedGeoLoss(true);
  loss.backward();
  return {loss.item<double>(), depth.grad()};
}

// Against ATen's composition in double: the same value and gradient to
// rounding, for both pixel sets; the gradient nonzero at many pixels.
TEST(FusedGeoLoss, EqualsTheComposedLossInDouble) {
  const GeoInputs in = MakeInputs(torch::kFloat64);
  for (const GeoPixelSet set : {GeoPixelSet::kUnion, GeoPixelSet::kIntersection}) {
    const auto [loss, grad] = LossAndGradient(in, true, set);
    const auto [expected_loss, expected_grad] = LossAndGradient(in, false, set);
    EXPECT_GT(expected_loss, 0.05);
    EXPECT_NEAR(loss, expected_loss, 1e-9 * expected_loss);
    const double scale = expected_grad.abs().max().item<double>();
    EXPECT_LT((grad - expected_grad).abs().max().item<double>(), 1e-7 * scale);
    EXPECT_GT((expected_grad.abs() > 1e-3 * scale).sum().item<int64_t>(), 500);
  }
  // The two sets differ here (the reference mask's band, the far patch).
  EXPECT_NE(LossAndGradient(in, true, GeoPixelSet::kUnion).first,
            LossAndGradient(in, true, GeoPixelSet::kIntersection).first);
}

// In float32 (training) within float's rounding of the composition's.
TEST(FusedGeoLoss, AgreesWithTheComposedLossInFloat) {
  const GeoInputs in = MakeInputs(torch::kFloat32);
  const auto [loss, grad] = LossAndGradient(in, true, GeoPixelSet::kUnion);
  const auto [expected_loss, expected_grad] = LossAndGradient(in, false, GeoPixelSet::kUnion);
  EXPECT_EQ(grad.scalar_type(), torch::kFloat32);
  EXPECT_NEAR(loss, expected_loss, 1e-4 * expected_loss);
  EXPECT_LT((grad - expected_grad).abs().max().item<double>(), 1e-3 * expected_grad.abs().max().item<double>());
}

// Declines what it does not cover: a projection that takes a gradient.
TEST(FusedGeoLoss, DeclinesInputsOtherThanDepthWithAGradient) {
  GeoInputs in = MakeInputs(torch::kFloat32);
  in.src_gt.requires_grad_(true);
  EXPECT_FALSE(FusedGeoLoss(in.depth, in.ref_proj, in.src_projs, in.src_gt, in.src_mask, in.ref_mask, 3, 0.01, 100,
                            GeoPixelSet::kUnion)
                   .defined());
}

// The tiny network's parameter gradients under the training loss: the same
// to rounding, and not bitwise (the fused pass, in double, ran).
TEST(FusedGeoLoss, NetworkGradientsAgreeWithTheComposedLoss) {
  SetFusedGeoLoss(false);
  const std::vector<torch::Tensor> expected = testing::TinyNetworkGradients();
  SetFusedGeoLoss(true);
  const std::vector<torch::Tensor> got = testing::TinyNetworkGradients();
  std::string why;
  EXPECT_TRUE(testing::GradientsAgree(got, expected, 1e-3, &why)) << why;
  bool all_equal = true;
  for (size_t k = 0; k < got.size(); ++k) {
    if (got[k].defined() && !torch::equal(got[k], expected[k])) all_equal = false;
  }
  EXPECT_FALSE(all_equal);
}

}  // namespace
}  // namespace wtmvs::model
