#include "model/functional/pointwise_conv.h"

#include <gtest/gtest.h>

#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// Output and the gradients of the volume, weight and bias equal the
// convolution's (in double), with and without bias, one and two batch items.
TEST(PointwiseConv3d, EqualsTheConvolution) {
  torch::manual_seed(3);
  for (const bool bias : {true, false}) {
    for (const int64_t B : {1, 2}) {
      torch::nn::Conv3d conv(torch::nn::Conv3dOptions(8, 5, 1).bias(bias));
      const torch::Tensor x0 = torch::randn({B, 8, 3, 6, 7}), grad = torch::randn({B, 5, 3, 6, 7});
      auto run = [&](bool product) {
        return testing::OutputAndGradients(*conv, product ? torch::kFloat32 : torch::kFloat64, x0, grad,
                                           [&](const torch::Tensor& x) {
                                             EXPECT_EQ(PointwiseConv3dAsProduct(x, *conv), product);
                                             return PointwiseConv3d(x, *conv);
                                           });
      };
      const std::vector<torch::Tensor> got = run(true), expected = run(false);
      for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].sizes(), expected[i].sizes()) << i;
      std::string why;
      EXPECT_TRUE(testing::GradientsAgree(got, expected, 1e-5, &why)) << "bias " << bias << " B " << B << ": " << why;
    }
  }
}

// Inference (eval mode, no autograd), other kernels and strides, the switch
// off: the convolution itself, bitwise.
TEST(PointwiseConv3d, DeclinesWhatItDoesNotCover) {
  torch::nn::Conv3d conv(torch::nn::Conv3dOptions(4, 3, 1));
  const torch::Tensor x = torch::randn({1, 4, 2, 5, 6});
  EXPECT_TRUE(PointwiseConv3dAsProduct(x, *conv));
  {
    torch::NoGradGuard no_grad;
    EXPECT_TRUE(PointwiseConv3dAsProduct(x, *conv));  // training mode without autograd: training's pass A
    conv->eval();
    EXPECT_FALSE(PointwiseConv3dAsProduct(x, *conv));
    EXPECT_TRUE(torch::equal(PointwiseConv3d(x, *conv), conv->forward(x)));
    conv->train();
  }
  torch::nn::Conv3d wide(torch::nn::Conv3dOptions(4, 3, 3).padding(1)), strided(torch::nn::Conv3dOptions(4, 3, 1).stride(2));
  EXPECT_FALSE(PointwiseConv3dAsProduct(x, *wide));
  EXPECT_FALSE(PointwiseConv3dAsProduct(x, *strided));
  EXPECT_FALSE(PointwiseConv3dAsProduct(x.to(torch::kFloat64), *conv));
  SetPointwiseConv3dAsProduct(false);
  EXPECT_FALSE(PointwiseConv3dAsProduct(x, *conv));
  EXPECT_TRUE(torch::equal(PointwiseConv3d(x, *conv), conv->forward(x)));
  SetPointwiseConv3dAsProduct(true);
}

}  // namespace
}  // namespace wtmvs::model
