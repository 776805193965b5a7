#include "model/functional/gelu.h"

#include <gtest/gtest.h>

namespace wtmvs::model {
namespace {

// GELU(h) and grad * GELU'(h) against the erf form in double, over values
// from -12 to 12 (the tails' underflow included) and a length that leaves
// a scalar tail in the threads' chunks.
TEST(GeluWithBackward, EqualsTheErfFormInDouble) {
  torch::manual_seed(2);
  const torch::Tensor h = torch::cat({torch::randn({70001}) * 3, torch::linspace(-12, 12, 2001)}).view({-1, 7});
  const torch::Tensor g0 = torch::randn(h.sizes());
  torch::Tensor grad = g0.clone();
  const torch::Tensor a = GeluWithBackward(h, grad);

  const torch::Tensor x = h.to(torch::kFloat64);
  const torch::Tensor cdf = 0.5 * (1 + torch::erf(x / std::sqrt(2.0)));
  const torch::Tensor expected_a = x * cdf;
  const torch::Tensor expected_grad = g0.to(torch::kFloat64) * (cdf + x * torch::exp(-0.5 * x * x) / std::sqrt(2 * M_PI));
  EXPECT_LT((a.to(torch::kFloat64) - expected_a).abs().max().item<double>(), 1e-6 * expected_a.abs().max().item<double>());
  EXPECT_LT((grad.to(torch::kFloat64) - expected_grad).abs().max().item<double>(),
            1e-6 * expected_grad.abs().max().item<double>());
  // Elementwise too: erf's absolute error (1.5e-7) times |x| / 2, and float's rounding.
  EXPECT_LT(((a.to(torch::kFloat64) - expected_a).abs() / (x.abs() + 1)).max().item<double>(), 3e-7);
  EXPECT_LT(((grad.to(torch::kFloat64) - expected_grad).abs() / ((x.abs() + 1) * g0.abs().to(torch::kFloat64) + 1e-30))
                .max()
                .item<double>(),
            1e-6);
  // And against ATen's own pair, to its error: ATen's AVX-512 GELU is up to
  // 1.1e-6 off the double form (x = 3.43; 9e-7 at x = -3.50, where ours is
  // 1.3e-7 off), so the two differ by up to 1.04e-6 there (AMD EPYC, Zen 5).
  EXPECT_TRUE(torch::allclose(a, torch::gelu(h), 1e-5, 2e-6));
  EXPECT_TRUE(torch::allclose(grad, torch::gelu_backward(g0, h), 1e-5, 2e-6));
}

// The forward alone is the pair's GELU, bitwise (the backward recomputes it).
TEST(Gelu, EqualsTheBackwardsRecomputedValues) {
  torch::manual_seed(3);
  const torch::Tensor h = torch::randn({5003, 3}) * 4;
  torch::Tensor grad = torch::randn(h.sizes());
  const torch::Tensor a = Gelu(h);
  EXPECT_TRUE(torch::equal(a, GeluWithBackward(h, grad)));
  EXPECT_TRUE(torch::allclose(a, torch::gelu(h), 1e-5, 2e-6));  // ATen's error, as above
  const torch::Tensor t = torch::randn({6, 9}).t();  // not contiguous: ATen's
  EXPECT_TRUE(torch::equal(Gelu(t), torch::gelu(t)));
}

// A double or a non-contiguous input takes ATen's gelu and gelu_backward.
TEST(GeluWithBackward, FallsBackToAten) {
  for (const bool transposed : {false, true}) {
    const auto dtype = transposed ? torch::kFloat32 : torch::kFloat64;
    torch::Tensor h = torch::randn({6, 9}, dtype), g0 = torch::randn({6, 9}, dtype);
    if (transposed) h = h.t(), g0 = g0.t();
    torch::Tensor grad = g0.clone();
    EXPECT_TRUE(torch::equal(GeluWithBackward(h, grad), torch::gelu(h))) << transposed;
    EXPECT_TRUE(torch::equal(grad, torch::gelu_backward(g0, h))) << transposed;
  }
}

}  // namespace
}  // namespace wtmvs::model
