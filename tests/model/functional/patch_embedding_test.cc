#include "model/functional/patch_embedding.h"

#include <gtest/gtest.h>

namespace wtmvs::model {
namespace {

namespace F = torch::nn::functional;

// Output and the gradients of the volume, weight and bias equal the strided
// convolution's (in double), for the Cost Transformer's 2 x 4 x 4 patches,
// an uneven kernel, and rows of 50 patches (five rows a product: blocks of
// rows, the last one short).
TEST(PatchEmbedding3d, EqualsTheStridedConvolution) {
  torch::manual_seed(5);
  for (const auto& [kernel, Wp] : {std::pair<std::vector<int64_t>, int64_t>{{2, 4, 4}, 5}, {{1, 3, 2}, 5},
                                   {{1, 2, 2}, 50}}) {
    const int64_t C = 9, E = 7;
    const torch::Tensor x0 = torch::randn({2, C, 4 * kernel[0], 3 * kernel[1], Wp * kernel[2]});
    const torch::Tensor w0 = torch::randn({E, C, kernel[0], kernel[1], kernel[2]}), b0 = torch::randn({E});
    const torch::Tensor grad = torch::randn({2, 4, 3, Wp, E});
    auto run = [&](bool patches) {
      const auto dtype = patches ? torch::kFloat32 : torch::kFloat64;
      auto leaf = [&](const torch::Tensor& t) { return t.to(dtype).detach().requires_grad_(true); };
      const torch::Tensor x = leaf(x0), w = leaf(w0), b = leaf(b0);
      const torch::Tensor out = patches ? PatchEmbedding3d(x, w, b)
                                        : F::conv3d(x, w, F::Conv3dFuncOptions().bias(b).stride(kernel))
                                              .permute({0, 2, 3, 4, 1});
      EXPECT_TRUE(out.defined());
      (out * grad.to(dtype)).sum().backward();
      return std::vector<torch::Tensor>{out.detach().to(torch::kFloat64), x.grad().to(torch::kFloat64),
                                        w.grad().to(torch::kFloat64), b.grad().to(torch::kFloat64)};
    };
    const std::vector<torch::Tensor> got = run(true), expected = run(false);
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i].sizes(), expected[i].sizes()) << i;
      const double scale = expected[i].abs().max().item<double>();
      EXPECT_GT(scale, 0) << i;
      EXPECT_LT((got[i] - expected[i]).abs().max().item<double>(), 1e-5 * scale) << "kernel " << kernel << " tensor " << i;
    }
  }
}

TEST(PatchEmbedding3d, DeclinesWhatItDoesNotCover) {
  const torch::Tensor x = torch::randn({1, 3, 4, 8, 8}), w = torch::randn({5, 3, 2, 4, 4}), b = torch::randn({5});
  {
    torch::NoGradGuard no_grad;  // inference: the convolution (no unfolded copy of the volume)
    EXPECT_FALSE(PatchEmbedding3d(x, w, b).defined());
  }
  EXPECT_FALSE(PatchEmbedding3d(torch::randn({1, 3, 4, 8, 6}), w, b).defined());  // W not a multiple of 4
  EXPECT_FALSE(PatchEmbedding3d(x.to(torch::kFloat64), w.to(torch::kFloat64), b.to(torch::kFloat64)).defined());
  SetPatchEmbedding3d(false);
  EXPECT_FALSE(PatchEmbedding3d(x, w, b).defined());
  SetPatchEmbedding3d(true);
  EXPECT_TRUE(PatchEmbedding3d(x, w, b).defined());
}

}  // namespace
}  // namespace wtmvs::model
