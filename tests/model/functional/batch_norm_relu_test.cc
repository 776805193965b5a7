#include "model/functional/batch_norm_relu.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// A batch norm (2-D or 3-D) with weights of both signs and biases around 0 (so that the
// ReLU cuts some of each channel and a negative scale flips its mask).
template <typename BatchNorm = torch::nn::BatchNorm2d>
BatchNorm RandomBatchNorm(int64_t channels) {
  BatchNorm bn(channels);
  torch::NoGradGuard no_grad;
  bn->weight.copy_(torch::rand({channels}) * 1.5 + 0.25);
  bn->weight.slice(0, 0, 1).mul_(-1);
  bn->bias.copy_(torch::randn({channels}) * 0.5);
  return bn;
}

// With the kernel in float32 (x's layout `format`) and ATen's batch norm in
// double (contiguous), each output and gradient (x, weight, bias) agree.
template <typename BatchNorm>
void ExpectEqualsTheModule(BatchNorm& bn, const std::vector<int64_t>& size, torch::MemoryFormat format) {
  const torch::Tensor x0 = torch::randn(size) * 2 + 30;  // far from zero: the shifted sums
  const torch::Tensor grad = torch::randn(size);
  auto run = [&](bool fused) {
    return testing::OutputAndGradients(*bn, fused ? torch::kFloat32 : torch::kFloat64, x0, grad,
                                       [&](const torch::Tensor& x) {
                                         const torch::Tensor input = fused ? x.contiguous(format) : x;
                                         EXPECT_EQ(BatchNormReLUFused(input, *bn), fused);
                                         const torch::Tensor y = BatchNormReLU(input, *bn);
                                         EXPECT_TRUE(y.is_contiguous(fused ? format : torch::MemoryFormat::Contiguous));
                                         return y;
                                       });
  };
  const std::vector<torch::Tensor> got = run(true), expected = run(false);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_TRUE(got[0].gt(0).any().item<bool>() && got[0].eq(0).any().item<bool>());  // the mask cuts
  for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].sizes(), expected[i].sizes()) << i;
  std::string why;
  EXPECT_TRUE(testing::GradientsAgree(got, expected, 2e-5, &why)) << "sizes " << torch::IntArrayRef(size) << ": " << why;
}

// Output and the gradients of x, weight and bias equal relu(bn(x)) in double
// (ATen's batch norm): channels-last for 8, 16 and 32 channels with rows
// fewer than and many times the kernel's float blocks; channels-first 2-D
// and 3-D, planes shorter than a vector, and longer than a segment with a
// tail that is not a whole vector.
TEST(BatchNormReLU, EqualsTheModulesInTraining) {
  torch::manual_seed(4);
  for (const int64_t C : {8, 16, 32}) {
    for (const std::vector<int64_t>& size : {std::vector<int64_t>{2, C, 5, 7}, std::vector<int64_t>{3, C, 40, 50}}) {
      torch::nn::BatchNorm2d bn = RandomBatchNorm(C);
      ExpectEqualsTheModule(bn, size, torch::MemoryFormat::ChannelsLast);
    }
  }
  torch::nn::BatchNorm2d bn = RandomBatchNorm(12);
  ExpectEqualsTheModule(bn, {3, 12, 2, 3}, torch::MemoryFormat::Contiguous);
  ExpectEqualsTheModule(bn, {2, 12, 37, 41}, torch::MemoryFormat::Contiguous);
  torch::nn::BatchNorm3d bn3 = RandomBatchNorm<torch::nn::BatchNorm3d>(5);
  ExpectEqualsTheModule(bn3, {2, 5, 7, 41, 61}, torch::MemoryFormat::Contiguous);  // planes of 17507
  ExpectEqualsTheModule(bn3, {1, 5, 3, 4, 5}, torch::MemoryFormat::Contiguous);
}

// The running mean and variance (unbiased) and the batch count move as
// BatchNorm2d's own forward moves them.
TEST(BatchNormReLU, UpdatesTheRunningStatisticsAsTheModule) {
  torch::manual_seed(5);
  torch::nn::BatchNorm2d fused = RandomBatchNorm(16), reference(16);
  {
    torch::NoGradGuard no_grad;
    reference->weight.copy_(fused->weight);
    reference->bias.copy_(fused->bias);
    fused->running_mean.fill_(0.5);
    reference->running_mean.fill_(0.5);
  }
  for (int step = 0; step < 2; ++step) {
    const torch::Tensor x = torch::randn({2, 16, 9, 11}) * 3 - 7;
    const torch::Tensor got = BatchNormReLU(x.contiguous(torch::MemoryFormat::ChannelsLast), *fused);
    const torch::Tensor expected = torch::relu(reference->forward(x));
    EXPECT_TRUE(got.is_contiguous(torch::MemoryFormat::ChannelsLast));
    EXPECT_TRUE(torch::allclose(got, expected, 1e-5, 1e-5));
  }
  EXPECT_TRUE(torch::allclose(fused->running_mean, reference->running_mean, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(fused->running_var, reference->running_var, 1e-5, 1e-6));
  EXPECT_EQ(fused->num_batches_tracked.item<int64_t>(), 2);
  EXPECT_EQ(reference->num_batches_tracked.item<int64_t>(), 2);
}

// Channels-last with channels not a multiple of 8 or 3-D, a strided input,
// double, the switch off, eval mode: not the kernel; in eval mode relu(bn(x))
// by the running statistics.
TEST(BatchNormReLU, DeclinesWhatItDoesNotCover) {
  torch::manual_seed(6);
  torch::nn::BatchNorm2d bn = RandomBatchNorm(8), odd = RandomBatchNorm(12);
  const torch::Tensor x = torch::randn({2, 8, 6, 5});
  const torch::Tensor last = x.contiguous(torch::MemoryFormat::ChannelsLast);
  EXPECT_TRUE(BatchNormReLUFused(last, *bn));
  EXPECT_TRUE(BatchNormReLUFused(x, *bn));
  EXPECT_TRUE(BatchNormReLUFused(torch::randn({2, 12, 6, 5}), *odd));
  EXPECT_FALSE(BatchNormReLUFused(torch::randn({2, 12, 6, 5}).contiguous(torch::MemoryFormat::ChannelsLast), *odd));
  EXPECT_FALSE(BatchNormReLUFused(torch::randn({2, 8, 6, 10}).slice(3, 0, 10, 2), *bn));
  torch::nn::BatchNorm3d bn3 = RandomBatchNorm<torch::nn::BatchNorm3d>(8);
  EXPECT_TRUE(BatchNormReLUFused(torch::randn({1, 8, 3, 4, 5}), *bn3));
  EXPECT_FALSE(BatchNormReLUFused(torch::randn({1, 8, 3, 4, 5}).contiguous(torch::MemoryFormat::ChannelsLast3d), *bn3));
  EXPECT_FALSE(BatchNormReLUFused(last.to(torch::kFloat64), *bn));
  SetBatchNormReLUFused(false);
  EXPECT_FALSE(BatchNormReLUFused(last, *bn));
  SetBatchNormReLUFused(true);
  // Eval mode: the running statistics (far from the batch's), not the batch's.
  bn->eval();
  {
    torch::NoGradGuard no_grad;
    bn->running_mean.fill_(2.f);
    bn->running_var.fill_(9.f);
  }
  EXPECT_FALSE(BatchNormReLUFused(last, *bn));
  const torch::Tensor expected = torch::relu((x - 2.f) / std::sqrt(9.f + 1e-5f) * bn->weight.view({1, 8, 1, 1}) +
                                             bn->bias.view({1, 8, 1, 1}));
  EXPECT_TRUE(torch::allclose(BatchNormReLU(last, *bn), expected, 1e-5, 1e-6));
}

}  // namespace
}  // namespace wtmvs::model
