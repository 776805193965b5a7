#include "model/functional/flop_counter.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model/functional/cpu_features.h"
#include "model/functional/small_head_attention.h"
#include "model/functional/warped_correlation.h"

namespace wtmvs::model {
namespace {

double CountedFlops(const std::function<void()>& fn) {
  torch::NoGradGuard no_grad;
  FlopCounter counter;
  fn();
  return counter.flops();
}

TEST(FlopCounter, ConvolutionsCountTwoPerMultiplyAdd) {
  // Conv2d 3 -> 8, 3x3, on 10x12 with padding 1: 8*10*12 outputs x 3*9 MACs.
  const torch::Tensor x2 = torch::randn({1, 3, 10, 12});
  EXPECT_DOUBLE_EQ(CountedFlops([&] { torch::conv2d(x2, torch::randn({8, 3, 3, 3}), {}, 1, 1); }),
                   2.0 * 8 * 10 * 12 * 3 * 9);
  // Strided Conv3d 4 -> 6, 3x3x3, stride 2, padding 1 on 6x8x10: output 3x4x5.
  const torch::Tensor x3 = torch::randn({2, 4, 6, 8, 10});
  EXPECT_DOUBLE_EQ(CountedFlops([&] { torch::conv3d(x3, torch::randn({6, 4, 3, 3, 3}), {}, 2, 1); }),
                   2.0 * 2 * 6 * 3 * 4 * 5 * 4 * 27);
  // Transposed Conv3d 4 -> 6: every input value scatters into 6 x 27 outputs.
  EXPECT_DOUBLE_EQ(CountedFlops([&] {
                     torch::conv_transpose3d(x3, torch::randn({4, 6, 3, 3, 3}), {}, 2, 1, 1);
                   }),
                   2.0 * 2 * 4 * 6 * 8 * 10 * 6 * 27);
  // Grouped: 8 -> 8 in 4 groups, 1x1: 2 input channels per output.
  EXPECT_DOUBLE_EQ(CountedFlops([&] {
                     torch::nn::functional::conv2d(torch::randn({1, 8, 5, 5}), torch::randn({8, 2, 1, 1}),
                                                   torch::nn::functional::Conv2dFuncOptions().groups(4));
                   }),
                   2.0 * 8 * 25 * 2);
}

TEST(FlopCounter, MatrixProductsAndLinearLayers) {
  const torch::Tensor a = torch::randn({7, 5}), b = torch::randn({5, 3});
  EXPECT_DOUBLE_EQ(CountedFlops([&] { torch::mm(a, b); }), 2.0 * 7 * 5 * 3);
  EXPECT_DOUBLE_EQ(CountedFlops([&] { torch::matmul(torch::randn({4, 7, 5}), torch::randn({4, 5, 3})); }),
                   2.0 * 4 * 7 * 5 * 3);
  torch::nn::Linear linear(16, 32);
  EXPECT_DOUBLE_EQ(CountedFlops([&] { linear(torch::randn({10, 16})); }), 2.0 * 10 * 16 * 32);
  // Element-wise work is not counted.
  EXPECT_DOUBLE_EQ(CountedFlops([&] { torch::relu(a * 2 + 1).softmax(1); }), 0.0);
}

TEST(FlopCounter, AttentionCountsBothProductsOnceOnEitherPath) {
#if TORCH_VERSION_MAJOR >= 2
  const torch::Tensor q = torch::randn({2, 4, 16, 8}), k = torch::randn({2, 4, 20, 8}), v = torch::randn({2, 4, 20, 8});
  const double expected = 2.0 * 2 * 4 * 16 * 20 * (8 + 8);
  EXPECT_DOUBLE_EQ(CountedFlops([&] { at::scaled_dot_product_attention(q, k, v); }), expected);
  const torch::Tensor mask = torch::randn({16, 20});
  EXPECT_DOUBLE_EQ(CountedFlops([&] { at::scaled_dot_product_attention(q, k, v, mask); }), expected);
  // The explicit path: the same two products through bmm.
  EXPECT_DOUBLE_EQ(CountedFlops([&] { torch::matmul(torch::matmul(q, k.transpose(-2, -1)).softmax(-1), v); }),
                   expected);
#else
  GTEST_SKIP() << "at::scaled_dot_product_attention needs LibTorch >= 2";
#endif
}

TEST(FlopCounter, SmallHeadAttentionCountsAsTheProducts) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  torch::NoGradGuard no_grad;
  const torch::Tensor q = torch::randn({2, 4, 16, 8}), k = torch::randn({2, 4, 16, 8}), v = torch::randn({2, 4, 16, 8});
  const double expected = 2.0 * 2 * 4 * 16 * 16 * (8 + 8);
  EXPECT_DOUBLE_EQ(CountedFlops([&] { ASSERT_TRUE(SmallHeadAttention(q, k, v, {}, {}).defined()); }), expected);
}

TEST(FlopCounter, WarpedCorrelationFusedAndUnfusedCountAlike) {
  const int64_t C = 64, H = 6, W = 7, D = 3;
  const torch::Tensor ref = torch::randn({1, C, H, W}), src = torch::randn({1, C, H, W});
  torch::Tensor proj = torch::eye(4).unsqueeze(0);
  proj[0][0][0] = 5;
  proj[0][1][1] = 5;
  torch::Tensor src_proj = proj.clone();
  src_proj[0][0][3] = -0.5;
  const torch::Tensor depth = torch::linspace(2, 3, D).view({1, D, 1, 1}).expand({1, D, H, W}).contiguous();
  SetFusedWarpCorrelation(true);
  const double fused = CountedFlops([&] { WarpedGroupCorrelation(ref, src, src_proj, proj, depth, 4); });
  SetFusedWarpCorrelation(false);
  const double unfused = CountedFlops([&] { WarpedGroupCorrelation(ref, src, src_proj, proj, depth, 4); });
  SetFusedWarpCorrelation(true);
  // 4 bilinear + 1 correlation multiply-adds per value, plus the small
  // products that project the pixels (3 % here, less at real sizes).
  const double values = static_cast<double>(C * D * H * W);
  EXPECT_GE(fused, 10 * values);
  EXPECT_LE(fused, 10.5 * values);
  EXPECT_GE(unfused, 10 * values);  // grid_sample 8 + correlation 2 per value
  EXPECT_LE(unfused, 10.5 * values);
}

TEST(FlopCounter, OnlyOneCounterAtATime) {
  FlopCounter first;
  EXPECT_THROW(FlopCounter second, std::logic_error);
}

}  // namespace
}  // namespace wtmvs::model
