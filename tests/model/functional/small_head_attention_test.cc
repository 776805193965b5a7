#include "model/functional/small_head_attention.h"

#include <cmath>

#include <gtest/gtest.h>

#include "model/functional/cpu_features.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// The definition: softmax(q k^T / sqrt(d) + bias + mask) v in double.
torch::Tensor Reference(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                        const torch::Tensor& bias, const torch::Tensor& mask) {
  const int64_t B_ = q.size(0), h = q.size(1), N = q.size(2), d = q.size(3);
  torch::Tensor s = torch::matmul(q.to(torch::kFloat64), k.to(torch::kFloat64).transpose(-2, -1)) / std::sqrt(d);
  if (bias.defined()) s = s + bias.to(torch::kFloat64).unsqueeze(0);
  if (mask.defined()) {
    const int64_t nW = mask.size(0);
    s = (s.view({B_ / nW, nW, h, N, N}) + mask.to(torch::kFloat64).unsqueeze(1).unsqueeze(0)).view({B_, h, N, N});
  }
  return torch::matmul(torch::softmax(s, -1), v.to(torch::kFloat64)).to(torch::kFloat32);
}

TEST(SmallHeadAttention, EqualsTheDefinition) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  torch::NoGradGuard no_grad;
  torch::manual_seed(4);
  for (const int64_t d : {4, 8, 16}) {
    const int64_t nW = 3, B_ = 2 * nW, h = 2, N = 40;
    // Scores spread over tens of units, so that the softmax is peaked in places.
    const torch::Tensor q = 3 * torch::randn({B_, h, N, d}), k = 3 * torch::randn({B_, h, N, d});
    const torch::Tensor v = torch::randn({B_, h, N, d});
    const torch::Tensor bias = torch::randn({h, N, N});
    const torch::Tensor mask = torch::zeros({nW, N, N}).masked_fill_(torch::rand({nW, N, N}) < 0.3, -100.f);
    for (const bool with_terms : {false, true}) {
      const torch::Tensor b = with_terms ? bias : torch::Tensor(), m = with_terms ? mask : torch::Tensor();
      const torch::Tensor out = SmallHeadAttention(q, k, v, b, m);
      ASSERT_TRUE(out.defined()) << d;
      const torch::Tensor expected = Reference(q, k, v, b, m);
      EXPECT_LT((out - expected).abs().max().item<double>(), 2e-6 * expected.abs().max().item<double>())
          << "d " << d << " terms " << with_terms;
    }
    // Non-contiguous inputs (heads split off a [B_, N, h d] tensor, as WindowAttention's).
    const torch::Tensor packed = torch::randn({B_, N, 3 * h * d});
    auto heads = [&](int64_t i) { return packed.slice(-1, i * h * d, (i + 1) * h * d).reshape({B_, N, h, d}).permute({0, 2, 1, 3}); };
    const torch::Tensor out = SmallHeadAttention(heads(0), heads(1), heads(2), bias, mask);
    ASSERT_TRUE(out.defined());
    const torch::Tensor expected = Reference(heads(0), heads(1), heads(2), bias, mask);
    EXPECT_LT((out - expected).abs().max().item<double>(), 2e-6 * expected.abs().max().item<double>()) << d;
  }
}

// The network's depth with the kernel equals the flash kernel's (the tiny
// preset's heads: 8 channels in WET and in the Cost Transformer).
TEST(SmallHeadAttention, NetworkDepthUnchanged) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  const WtMvsNetOutput kernel = testing::TinyNetworkOutput();
  SetSmallHeadAttention(false);
  const WtMvsNetOutput flash = testing::TinyNetworkOutput();
  SetSmallHeadAttention(true);
  const torch::Tensor rel = (kernel.depth - flash.depth).abs() / flash.depth;
  EXPECT_LT(rel.max().item<double>(), 1e-4);
  EXPECT_LT((kernel.stages[2].prob - flash.stages[2].prob).abs().max().item<double>(), 1e-4);
}

TEST(SmallHeadAttention, DeclinesWhatItDoesNotCover) {
  torch::NoGradGuard no_grad;
  const torch::Tensor q = torch::randn({2, 2, 40, 32});  // 32 channels a head
  EXPECT_FALSE(SmallHeadAttention(q, q, q, {}, {}).defined());
  const torch::Tensor odd = torch::randn({2, 2, 36, 4});  // N not a multiple of 8
  EXPECT_FALSE(SmallHeadAttention(odd, odd, odd, {}, {}).defined());
  const torch::Tensor wide = torch::randn({2, 2, 40, 4}, torch::kFloat64);
  EXPECT_FALSE(SmallHeadAttention(wide, wide, wide, {}, {}).defined());
  SetSmallHeadAttention(false);
  const torch::Tensor fits = torch::randn({2, 2, 40, 4});
  EXPECT_FALSE(SmallHeadAttention(fits, fits, fits, {}, {}).defined());
  SetSmallHeadAttention(true);
  torch::GradMode::set_enabled(true);
  EXPECT_FALSE(SmallHeadAttention(fits, fits, fits, {}, {}).defined());
}

}  // namespace
}  // namespace wtmvs::model
