#include "model/cost_volume.h"

#include <gtest/gtest.h>

#include "model/functional/warping.h"
#include "model/wtmvsnet.h"

namespace wtmvs::model {
namespace {

TEST(GroupWiseCorrelation, EqualsAHandComputation) {
  const torch::Tensor ref = torch::arange(4, torch::kFloat32).view({1, 4, 1, 1});        // 0 1 2 3
  const torch::Tensor warped = torch::ones({1, 4, 2, 1, 1}) * torch::tensor({1.f, 2.f}).view({1, 1, 2, 1, 1});
  const torch::Tensor corr = GroupWiseCorrelation(ref, warped, 2);  // groups {0,1} and {2,3}
  ASSERT_EQ(corr.sizes(), torch::IntArrayRef({1, 2, 2, 1, 1}));
  EXPECT_FLOAT_EQ(corr[0][0][0][0][0].item<float>(), 0.5f);  // (0 + 1) / 2 * 1
  EXPECT_FLOAT_EQ(corr[0][1][1][0][0].item<float>(), 5.f);   // (2 + 3) / 2 * 2
}

TEST(CostVolume, CorrelationPeaksAtTheTrueDepthOfATexturedPlane) {
  torch::NoGradGuard no_grad;
  const int64_t H = 32, W = 40, C = 8;
  const double z0 = 4.0, f = 40, baseline = 0.4;
  const torch::Tensor K = torch::tensor({f, 0.0, 19.5, 0.0, f, 15.5, 0.0, 0.0, 1.0}, torch::kFloat32).view({1, 3, 3});
  torch::Tensor E_src = torch::eye(4).unsqueeze(0);
  E_src[0][0][3] = -baseline;
  // Random texture on the plane: the source is the reference shifted by the disparity f b / z0 = 4 px.
  const torch::Tensor ref = torch::randn({1, C, H, W + 4});
  const torch::Tensor src = ref.slice(3, 4, W + 4);
  const torch::Tensor ref_view = ref.slice(3, 0, W);
  CostVolume volume(CostVolumeOptions(4).use_view_weights(false));
  const torch::Tensor hyp = InitialHypotheses(torch::tensor({2.f}), torch::tensor({8.f}), 25, H, W, DepthSampling::kInverse);
  std::vector<torch::Tensor> weights;
  const torch::Tensor cost = volume->forward(ref_view.contiguous(), {src.contiguous()},
                                             ProjectionMatrix(K, torch::eye(4).unsqueeze(0)), {ProjectionMatrix(K, E_src)}, hyp, &weights);
  ASSERT_EQ(cost.sizes(), torch::IntArrayRef({1, 4, 25, H, W}));
  const torch::Tensor score = cost.mean(1).slice(2, 8, 30).mean({2, 3}).squeeze(0);  // [D]
  const int64_t best = score.argmax().item<int64_t>();
  EXPECT_NEAR(hyp[0][best][0][0].item<float>(), z0, 0.25);
}

}  // namespace
}  // namespace wtmvs::model

namespace wtmvs::model {
namespace {

TEST(PixelwiseNet, InferenceDepthChunksEqualTheWholeVolume) {
  torch::manual_seed(4);
  PixelwiseNet net(4);
  net->eval();
  const torch::Tensor corr = torch::randn({1, 4, 21, 6, 7});  // 21 depths: chunks of 8, 8, 5
  const torch::Tensor whole = net->forward(corr).detach();   // autograd on: one pass over all depths
  torch::NoGradGuard no_grad;
  const torch::Tensor chunked = net->forward(corr);
  ASSERT_EQ(chunked.sizes(), torch::IntArrayRef({1, 1, 6, 7}));
  EXPECT_TRUE(torch::allclose(chunked, whole, 1e-5, 1e-6));
  // Sigmoid weights: in (0, 1].
  EXPECT_TRUE((chunked <= 1).all().item<bool>() && (chunked > 0).all().item<bool>());
}

// In training mode without autograd (training's pass A), batch norm's
// statistics are the whole volume's, as with autograd: the same weights and
// the same running statistics after one call.
TEST(PixelwiseNet, TrainingModeWithoutAutogradNormalisesTheWholeVolume) {
  torch::manual_seed(6);
  PixelwiseNet with_grad(4), without_grad(4);
  torch::NoGradGuard outer;
  for (size_t i = 0; i < with_grad->parameters().size(); ++i) {
    without_grad->parameters()[i].copy_(with_grad->parameters()[i]);
  }
  const torch::Tensor corr = torch::randn({1, 4, 21, 6, 7}) + torch::linspace(-2, 2, 21).view({1, 1, 21, 1, 1});
  torch::Tensor expected;
  {
    torch::AutoGradMode grad(true);
    expected = with_grad->forward(corr).detach();
  }
  const torch::Tensor got = without_grad->forward(corr);
  EXPECT_TRUE(torch::allclose(got, expected, 1e-5, 1e-6)) << (got - expected).abs().max().item<float>();
  const auto a = with_grad->named_buffers(), b = without_grad->named_buffers();
  for (const auto& item : a) {
    EXPECT_TRUE(torch::allclose(b[item.key()].to(torch::kFloat64), item.value().to(torch::kFloat64), 1e-5, 1e-6))
        << item.key();
  }
}

}  // namespace
}  // namespace wtmvs::model
