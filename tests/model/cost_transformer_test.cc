#include "model/cost_transformer.h"

#include <gtest/gtest.h>

#include "model/regnet3d.h"

namespace wtmvs::model {
namespace {

TEST(CostTransformer, AnyVolumeSizeReturnsOneLogitPerHypothesis) {
  CostTransformer ct(CostTransformerOptions(4, 8).window({2, 4, 5}).num_blocks(3).num_heads(1).mlp_ratio(2));
  for (const auto& size : std::vector<std::vector<int64_t>>{{1, 4, 8, 16, 20}, {2, 4, 5, 13, 17}, {1, 4, 2, 25, 33}}) {
    const torch::Tensor logits = ct->forward(torch::randn(size));
    EXPECT_EQ(logits.sizes(), torch::IntArrayRef({size[0], size[2], size[3], size[4]}));
    EXPECT_TRUE(torch::isfinite(logits).all().item<bool>());
  }
}

TEST(CostTransformer, PaperConfigurationAtStageOneTrainingSize) {
  torch::NoGradGuard no_grad;
  CostTransformer ct(CostTransformerOptions(8, 32));  // window 2x8x10, 3 blocks
  EXPECT_EQ(ct->forward(torch::randn({1, 8, 48, 32, 40})).sizes(), torch::IntArrayRef({1, 48, 32, 40}));
}

TEST(CostTransformer, GradientsReachEveryParameter) {
  CostTransformer ct(CostTransformerOptions(4, 8).window({2, 4, 4}).num_blocks(2).num_heads(1));
  ct->forward(torch::randn({1, 4, 8, 16, 16})).pow(2).mean().backward();
  for (const auto& p : ct->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0) << p.key();
  }
}

TEST(CostTransformer, FoldedHeadEqualsExpansionThenConvolution) {
  // The head as the paper draws it: Linear C' -> 2*4*4*G, patch expansion to
  // [B, G, 2D', 4H', 4W'], a 1x1x1 convolution G -> 1.
  const int64_t B = 2, Dp = 3, Hp = 2, Wp = 5, C = 6, G = 4;
  torch::manual_seed(3);
  const torch::Tensor x = torch::randn({B, Dp, Hp, Wp, C});
  const torch::Tensor ew = torch::randn({32 * G, C}), eb = torch::randn({32 * G});
  const torch::Tensor pw = torch::randn({1, G, 1, 1, 1}), pb = torch::randn({1});
  const torch::Tensor expanded = torch::linear(x, ew, eb)
                                     .view({B, Dp, Hp, Wp, 2, 4, 4, G})
                                     .permute({0, 7, 1, 4, 2, 5, 3, 6})
                                     .reshape({B, G, 2 * Dp, 4 * Hp, 4 * Wp});
  const torch::Tensor expected = torch::conv3d(expanded, pw, pb).squeeze(1);
  const torch::Tensor folded = PatchExpansionLogits(x, ew, eb, pw, pb, G);
  ASSERT_EQ(folded.sizes(), expected.sizes());
  EXPECT_LT((folded - expected).abs().max().item<double>(), 1e-4 * expected.abs().max().item<double>());
}

TEST(CostRegNet, AnyVolumeSize) {
  CostRegNet net(CostRegNetOptions(4, 4));
  EXPECT_EQ(net->forward(torch::randn({1, 4, 5, 13, 17})).sizes(), torch::IntArrayRef({1, 5, 13, 17}));
  EXPECT_EQ(net->forward(torch::randn({2, 4, 8, 16, 16})).sizes(), torch::IntArrayRef({2, 8, 16, 16}));
}

}  // namespace
}  // namespace wtmvs::model
