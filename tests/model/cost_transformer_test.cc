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

TEST(CostRegNet, AnyVolumeSize) {
  CostRegNet net(CostRegNetOptions(4, 4));
  EXPECT_EQ(net->forward(torch::randn({1, 4, 5, 13, 17})).sizes(), torch::IntArrayRef({1, 5, 13, 17}));
  EXPECT_EQ(net->forward(torch::randn({2, 4, 8, 16, 16})).sizes(), torch::IntArrayRef({2, 8, 16, 16}));
}

}  // namespace
}  // namespace wtmvs::model
