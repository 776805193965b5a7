#include "model/functional/channels_last_conv.h"

#include <tuple>

#include <gtest/gtest.h>

#include "model/functional/cpu_features.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

torch::Tensor ChannelsLast(const torch::Tensor& t) { return t.contiguous(torch::MemoryFormat::ChannelsLast); }

// The weight gradient equals ATen's in double for 1x1, 3x3 and 5x5 kernels,
// strides 1 and 2, the padding that keeps the size and none, rows longer
// than one column block (70 > 64) and short odd ones, 8 to 24 channels:
// every tap's border columns and rows count (a tap that skips its first or
// last valid column, or a second column block, is off by whole products).
TEST(ConvWeightGradient, EqualsTheConvolutionsInDouble) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "needs AVX2 + FMA";
  torch::manual_seed(5);
  // in, out, kernel, stride, padding, H, W
  const std::vector<std::tuple<int64_t, int64_t, int64_t, int64_t, int64_t, int64_t, int64_t>> cases = {
      {8, 8, 3, 1, 1, 9, 70},  {16, 8, 3, 1, 1, 6, 13}, {8, 24, 5, 2, 2, 11, 70}, {24, 16, 5, 2, 2, 8, 9},
      {8, 16, 1, 1, 0, 5, 67}, {16, 8, 3, 1, 0, 7, 12}, {8, 8, 3, 2, 1, 10, 66}};
  for (const auto& [in, out, k, stride, padding, H, W] : cases) {
    const torch::Tensor x = torch::randn({2, in, H, W}, torch::kFloat64);
    const torch::Tensor w = torch::randn({out, in, k, k}, torch::kFloat64);
    const torch::Tensor y = torch::conv2d(x, w, {}, stride, padding);
    const torch::Tensor grad = torch::randn(y.sizes(), torch::kFloat64);
    const torch::Tensor expected = std::get<1>(at::convolution_backward(
        grad, x, w, c10::nullopt, {stride, stride}, {padding, padding}, {1, 1}, false, {0, 0}, 1, {false, true, false}));
    const torch::Tensor got =
        ConvWeightGradient(ChannelsLast(x.to(torch::kFloat32)), ChannelsLast(grad.to(torch::kFloat32)), k, stride, padding);
    ASSERT_EQ(got.sizes(), expected.sizes());
    const double error = (got.to(torch::kFloat64) - expected).abs().max().item<double>();
    EXPECT_LT(error, 1e-5 * expected.abs().max().item<double>())
        << in << " -> " << out << " k " << k << " stride " << stride << " padding " << padding << " " << H << "x" << W;
  }
  EXPECT_THROW(ConvWeightGradient(ChannelsLast(torch::randn({1, 8, 6, 6})), torch::randn({1, 8, 6, 6}), 3, 1, 1),
               c10::Error);  // the gradient channels-first
  EXPECT_THROW(ConvWeightGradient(ChannelsLast(torch::randn({1, 8, 6, 6})), ChannelsLast(torch::randn({1, 8, 5, 6})),
                                  3, 1, 1),
               c10::Error);  // not the output's size
}

// Under autograd: the output bitwise the module's (the same ATen
// convolution), the gradients of the input, weight and bias those of the
// module in double.
TEST(ChannelsLastConv2d, EqualsTheModuleInDouble) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "needs AVX2 + FMA";
  torch::manual_seed(6);
  for (const bool bias : {false, true}) {
    for (const auto& [k, stride] : {std::pair<int64_t, int64_t>{3, 1}, {5, 2}, {1, 1}}) {
      torch::nn::Conv2d conv(torch::nn::Conv2dOptions(16, 8, k).stride(stride).padding(k / 2).bias(bias));
      const torch::Tensor x0 = torch::randn({3, 16, 20, 70});
      torch::Tensor reference;
      {
        torch::NoGradGuard no_grad;
        reference = conv->forward(ChannelsLast(x0));
      }
      const torch::Tensor grad = torch::randn(reference.sizes());
      auto run = [&](bool own) {
        return testing::OutputAndGradients(*conv, own ? torch::kFloat32 : torch::kFloat64, x0, grad,
                                           [&](const torch::Tensor& x) {
                                             const torch::Tensor xc = ChannelsLast(x);
                                             EXPECT_EQ(ChannelsLastConv2dCovers(xc, *conv), own);
                                             return own ? ChannelsLastConv2d(xc, *conv) : conv->forward(x);
                                           });
      };
      const std::vector<torch::Tensor> got = run(true), expected = run(false);
      ASSERT_EQ(got.size(), bias ? 4u : 3u);
      EXPECT_TRUE(torch::equal(got[0], reference.to(torch::kFloat64))) << "k " << k;
      std::string why;
      EXPECT_TRUE(testing::GradientsAgree(got, expected, 1e-5, &why)) << "bias " << bias << " k " << k << ": " << why;
    }
  }
}

// Inference (no autograd), channels-first input, channel counts that are not
// multiples of 8, dilation, groups, other padding modes, double, the switch
// off: conv.forward itself, bitwise.
TEST(ChannelsLastConv2d, DeclinesWhatItDoesNotCover) {
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(8, 16, 3).padding(1).bias(false));
  const torch::Tensor x = ChannelsLast(torch::randn({2, 8, 9, 10}));
  EXPECT_EQ(ChannelsLastConv2dCovers(x, *conv), CpuHasAvx2Fma());
  {
    torch::NoGradGuard no_grad;
    EXPECT_FALSE(ChannelsLastConv2dCovers(x, *conv));
    EXPECT_TRUE(torch::equal(ChannelsLastConv2d(x, *conv), conv->forward(x)));
  }
  EXPECT_FALSE(ChannelsLastConv2dCovers(x.contiguous(), *conv));
  torch::nn::Conv2d rgb(torch::nn::Conv2dOptions(3, 8, 3).padding(1));
  EXPECT_FALSE(ChannelsLastConv2dCovers(ChannelsLast(torch::randn({1, 3, 9, 10})), *rgb));
  torch::nn::Conv2d dilated(torch::nn::Conv2dOptions(8, 16, 3).padding(2).dilation(2));
  torch::nn::Conv2d grouped(torch::nn::Conv2dOptions(8, 16, 3).padding(1).groups(2));
  torch::nn::Conv2d reflect(torch::nn::Conv2dOptions(8, 16, 3).padding(1).padding_mode(torch::kReflect));
  torch::nn::Conv2d same(torch::nn::Conv2dOptions(8, 16, 3).padding(torch::kSame));
  torch::nn::Conv2d uneven(torch::nn::Conv2dOptions(8, 16, {3, 1}).padding({1, 0}));
  for (auto* c : {&dilated, &grouped, &reflect, &same, &uneven}) EXPECT_FALSE(ChannelsLastConv2dCovers(x, **c));
  EXPECT_FALSE(ChannelsLastConv2dCovers(x.to(torch::kFloat64), *conv));
  SetChannelsLastConv2d(false);
  EXPECT_FALSE(ChannelsLastConv2dCovers(x, *conv));
  SetChannelsLastConv2d(true);
}

}  // namespace
}  // namespace wtmvs::model
