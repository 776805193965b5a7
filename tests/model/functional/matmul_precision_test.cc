#include "model/functional/matmul_precision.h"

#include <cstdio>

#include <gtest/gtest.h>

#include "model/checkpoint.h"
#include "model/default_weights.h"
#include "model/wtmvsnet.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// Restores the process-wide setting however a test ends.
struct PrecisionSwitch {
  explicit PrecisionSwitch(MatmulPrecision p) { SetMatmulPrecision(p); }
  ~PrecisionSwitch() { SetMatmulPrecision(MatmulPrecision::kFloat32); }
};

double MaxRelative(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max()).item<double>();
}

// fp32 is torch's own product; bf16 is a float32 tensor that differs by
// bfloat16 rounding (8 significant bits: ~0.4 % per operand), no more.
TEST(PrecisionMatmul, Bf16RoundsTheOperandsOnly) {
  torch::manual_seed(1);
  const torch::Tensor a = torch::randn({4, 3, 49, 32}), b = torch::randn({4, 3, 32, 49});
  EXPECT_TRUE(torch::equal(PrecisionMatmul(a, b), torch::matmul(a, b)));
  PrecisionSwitch bf16(MatmulPrecision::kBFloat16);
  const torch::Tensor low = PrecisionMatmul(a, b);
  EXPECT_EQ(low.scalar_type(), torch::kFloat32);
  EXPECT_FALSE(torch::equal(low, torch::matmul(a, b)));
  EXPECT_LT(MaxRelative(low, torch::matmul(a, b)), 2e-2);
  const torch::Tensor rounded = torch::matmul(a.to(torch::kBFloat16).to(torch::kFloat32),
                                              b.to(torch::kBFloat16).to(torch::kFloat32));
  EXPECT_LT(MaxRelative(low, rounded), 1e-2);  // only the output's rounding on top
}

TEST(PrecisionLinear, Bf16MatchesLinearWithAndWithoutBiasAndPassesGradients) {
  torch::manual_seed(2);
  torch::nn::Linear with_bias(64, 96), no_bias(torch::nn::LinearOptions(64, 96).bias(false));
  const torch::Tensor x = torch::randn({2, 5, 7, 64}, torch::requires_grad());
  const torch::Tensor exact = with_bias(x);
  EXPECT_TRUE(torch::equal(PrecisionLinear(x, with_bias), exact));
  PrecisionSwitch bf16(MatmulPrecision::kBFloat16);
  const torch::Tensor low = PrecisionLinear(x, with_bias);
  EXPECT_LT(MaxRelative(low, exact), 2e-2);
  EXPECT_LT(MaxRelative(PrecisionLinear(x, no_bias), no_bias(x)), 2e-2);
  low.sum().backward();
  ASSERT_TRUE(with_bias->weight.grad().defined());
  ASSERT_TRUE(x.grad().defined());
  const torch::Tensor expected_bias_grad = torch::full({96}, 2.0 * 5 * 7);
  EXPECT_TRUE(torch::allclose(with_bias->bias.grad(), expected_bias_grad));
  EXPECT_LT(MaxRelative(with_bias->weight.grad(), x.sum({0, 1, 2}).expand({96, 64})), 2e-2);
}

// The shipped network in bf16 on a rendered scene: depth within 1 % of the
// depth range of fp32's almost everywhere on the object.
TEST(PrecisionMatmul, ShippedNetworkDepthCloseToFp32) {
  const std::string checkpoint = DefaultCheckpointPath();
  WtMvsNet net(ReadCheckpointInfo(checkpoint).options);
  LoadCheckpoint(checkpoint, *net);
  net->eval();
  torch::NoGradGuard no_grad;
  const testing::SyntheticBatch batch = testing::MakeSyntheticBatch(3, 128, 160);
  const auto exact = net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  PrecisionSwitch bf16(MatmulPrecision::kBFloat16);
  const auto low = net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  const torch::Tensor diff = (low.depth - exact.depth).abs() / (batch.depth_max - batch.depth_min);
  const torch::Tensor object = batch.depth.select(1, 0) > 0;
  std::printf("bf16 vs fp32: max %.4f, within 1 %% of the range %.4f\n", diff.max().item<double>(),
              (diff < 0.01).masked_select(object).to(torch::kFloat32).mean().item<double>());
  EXPECT_GT(diff.max().item<double>(), 0.0);  // bf16 did run
  EXPECT_GT((diff < 0.01).masked_select(object).to(torch::kFloat32).mean().item<double>(), 0.97);
}

}  // namespace
}  // namespace wtmvs::model
