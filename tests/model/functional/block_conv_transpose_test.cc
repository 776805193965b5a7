#include "model/functional/block_conv_transpose.h"

#include <gtest/gtest.h>

#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// Output and the gradients of the input, weight and bias equal the
// transposed convolution's (in double, channels-first), with and without
// bias, one and two batch items, the Cost Transformer's 1 x 2 x 2 blocks and
// a 2 x 3 x 2 one.
TEST(BlockConvTranspose3d, EqualsTheTransposedConvolution) {
  torch::manual_seed(3);
  for (const bool bias : {true, false}) {
    for (const int64_t B : {1, 2}) {
      for (const std::vector<int64_t>& k : {std::vector<int64_t>{1, 2, 2}, std::vector<int64_t>{2, 3, 2}}) {
        torch::nn::ConvTranspose3d conv(
            torch::nn::ConvTranspose3dOptions(6, 5, {k[0], k[1], k[2]}).stride({k[0], k[1], k[2]}).bias(bias));
        const torch::Tensor x0 = torch::randn({B, 3, 4, 7, 6});  // channels-last [B, D, H, W, Cin]
        const torch::Tensor grad = torch::randn({B, 3 * k[0], 4 * k[1], 7 * k[2], 5});
        auto run = [&](bool product) {
          return testing::OutputAndGradients(*conv, product ? torch::kFloat32 : torch::kFloat64, x0, grad,
                                             [&](const torch::Tensor& x) {
                                               EXPECT_EQ(BlockConvTranspose3dAsProduct(x, *conv), product);
                                               return BlockConvTranspose3d(x, *conv);
                                             });
        };
        const std::vector<torch::Tensor> got = run(true), expected = run(false);
        for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].sizes(), expected[i].sizes()) << i;
        std::string why;
        EXPECT_TRUE(testing::GradientsAgree(got, expected, 1e-5, &why)) << "bias " << bias << " B " << B << " kernel " << k[0] << k[1] << k[2] << ": " << why;
      }
    }
  }
}

// Inference (eval mode, no autograd), overlapping or padded kernels, double,
// the switch off: the transposed convolution itself, bitwise.
TEST(BlockConvTranspose3d, DeclinesWhatItDoesNotCover) {
  torch::nn::ConvTranspose3d conv(torch::nn::ConvTranspose3dOptions(4, 3, {1, 2, 2}).stride({1, 2, 2}));
  const torch::Tensor x = torch::randn({1, 2, 5, 6, 4});
  auto reference = [&](torch::nn::ConvTranspose3d& c) {
    return c->forward(x.permute({0, 4, 1, 2, 3})).permute({0, 2, 3, 4, 1});
  };
  EXPECT_TRUE(BlockConvTranspose3dAsProduct(x, *conv));
  {
    torch::NoGradGuard no_grad;
    EXPECT_TRUE(BlockConvTranspose3dAsProduct(x, *conv));  // training mode without autograd: training's pass A
    conv->eval();
    EXPECT_FALSE(BlockConvTranspose3dAsProduct(x, *conv));
    EXPECT_TRUE(torch::equal(BlockConvTranspose3d(x, *conv), reference(conv)));
    conv->train();
  }
  torch::nn::ConvTranspose3d overlapping(torch::nn::ConvTranspose3dOptions(4, 3, {1, 3, 3}).stride({1, 2, 2}));
  torch::nn::ConvTranspose3d padded(torch::nn::ConvTranspose3dOptions(4, 3, 2).stride(2).padding(1));
  torch::nn::ConvTranspose3d output_padded(torch::nn::ConvTranspose3dOptions(4, 3, 2).stride(2).output_padding(1));
  EXPECT_FALSE(BlockConvTranspose3dAsProduct(x, *overlapping));
  EXPECT_FALSE(BlockConvTranspose3dAsProduct(x, *padded));
  EXPECT_FALSE(BlockConvTranspose3dAsProduct(x, *output_padded));
  EXPECT_FALSE(BlockConvTranspose3dAsProduct(x.to(torch::kFloat64), *conv));
  SetBlockConvTranspose3dAsProduct(false);
  EXPECT_FALSE(BlockConvTranspose3dAsProduct(x, *conv));
  EXPECT_TRUE(torch::equal(BlockConvTranspose3d(x, *conv), reference(conv)));
  SetBlockConvTranspose3dAsProduct(true);
}

}  // namespace
}  // namespace wtmvs::model
