#include "model/functional/small_head_attention.h"

#include <gtest/gtest.h>

#include <cmath>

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

// The kernel's widths and window sizes to try: N = 40 runs the AVX2 kernels
// only, N = 48 the AVX-512 ones too where the CPU has AVX-512 F (otherwise
// both passes of N = 48 run AVX2).
struct Variant {
  int64_t N;
  bool avx512;
};
const Variant kVariants[] = {{40, true}, {48, false}, {48, true}};

// Sets the AVX-512 switch for a scope, on again after it.
class Avx512Allowed {
 public:
  explicit Avx512Allowed(bool allowed) { SetSmallHeadAttentionAvx512(allowed); }
  ~Avx512Allowed() { SetSmallHeadAttentionAvx512(true); }
};

TEST(SmallHeadAttention, EqualsTheDefinition) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  torch::NoGradGuard no_grad;
  torch::manual_seed(4);
  for (const auto [N, avx512] : kVariants) {
    const Avx512Allowed width(avx512);
    for (const int64_t d : {4, 8, 16}) {
      const int64_t nW = 3, B_ = 2 * nW, h = 2;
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
            << "d " << d << " terms " << with_terms << " N " << N << " AVX-512 " << SmallHeadAttentionUsesAvx512(N);
      }
      // Non-contiguous inputs (heads split off a [B_, N, h d] tensor, as WindowAttention's).
      const torch::Tensor packed = torch::randn({B_, N, 3 * h * d});
      auto heads = [&](int64_t i) {
        return packed.slice(-1, i * h * d, (i + 1) * h * d).reshape({B_, N, h, d}).permute({0, 2, 1, 3});
      };
      const torch::Tensor out = SmallHeadAttention(heads(0), heads(1), heads(2), bias, mask);
      ASSERT_TRUE(out.defined());
      const torch::Tensor expected = Reference(heads(0), heads(1), heads(2), bias, mask);
      EXPECT_LT((out - expected).abs().max().item<double>(), 2e-6 * expected.abs().max().item<double>()) << d;
    }
  }
}

// Under autograd: the output and the gradients of q, k, v and the bias equal
// the definition's (in double), with and without bias and mask, for
// non-contiguous heads as WindowAttention passes them.
TEST(SmallHeadAttention, GradientsEqualTheDefinition) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  torch::manual_seed(6);
  for (const auto [N, avx512] : kVariants) {
    const Avx512Allowed width(avx512);
    for (const int64_t d : {4, 8, 16}) {
      const int64_t nW = 3, B_ = 2 * nW, h = 2;
      const torch::Tensor packed = torch::randn({B_, N, 3 * h * d});
      const torch::Tensor bias0 = torch::randn({h, N, N});
      const torch::Tensor mask = torch::zeros({nW, N, N}).masked_fill_(torch::rand({nW, N, N}) < 0.3, -100.f);
      const torch::Tensor grad_out = torch::randn({B_, h, N, d});
      for (const bool with_terms : {false, true}) {
        auto run = [&](bool kernel) {
          const torch::Tensor x = (3 * packed).detach().requires_grad_(true);
          const torch::Tensor bias = bias0.clone().requires_grad_(true);
          auto heads = [&](int64_t i) {
            return x.slice(-1, i * h * d, (i + 1) * h * d).reshape({B_, N, h, d}).permute({0, 2, 1, 3});
          };
          const torch::Tensor b = with_terms ? bias : torch::Tensor(), m = with_terms ? mask : torch::Tensor();
          const torch::Tensor out = kernel ? SmallHeadAttention(heads(0), heads(1), heads(2), b, m)
                                           : Reference(heads(0), heads(1), heads(2), b, m);
          EXPECT_TRUE(out.defined());
          (out * grad_out).sum().backward();
          return std::vector<torch::Tensor>{out.detach(), x.grad(), with_terms ? bias.grad() : torch::zeros({1})};
        };
        const std::vector<torch::Tensor> got = run(true), expected = run(false);
        for (size_t i = 0; i < got.size(); ++i) {
          ASSERT_TRUE(got[i].defined()) << d << " " << i;
          const double scale = expected[i].abs().max().item<double>();
          EXPECT_LT((got[i] - expected[i]).abs().max().item<double>(), 2e-5 * scale + 1e-12)
              << "d " << d << " terms " << with_terms << " output " << i << " N " << N << " AVX-512 "
              << SmallHeadAttentionUsesAvx512(N);
        }
        EXPECT_GT(expected[1].abs().max().item<double>(), 0);
      }
    }
  }
}

// Packed rows as WindowAttention passes them: self-attention on [T, 3C]
// rows gathered through a token table (a permutation, as shifted windows
// of a grid), and cross-attention on q [T, C] with kv [T, 2C]; the output
// and the gradients of the packed inputs and the bias equal the definition's
// on the gathered windows, scattered back (in double).
TEST(SmallHeadAttentionRows, GradientsEqualTheDefinition) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  torch::manual_seed(8);
  for (const auto [N, avx512] : kVariants) {
    const Avx512Allowed width(avx512);
    for (const int64_t d : {4, 8, 16}) {
      const int64_t nW = 3, B_ = 2 * nW, h = 2, C = h * d, T = B_ * N;
      const torch::Tensor bias0 = torch::randn({h, N, N});
      const torch::Tensor mask = torch::zeros({nW, N, N}).masked_fill_(torch::rand({nW, N, N}) < 0.3, -100.f);
      const torch::Tensor grad_out = torch::randn({T, C});
      const torch::Tensor tokens = torch::randperm(T, torch::kInt32);
      for (const bool cross : {false, true}) {
        const torch::Tensor a0 = 3 * torch::randn({T, cross ? C : 3 * C}), kv0 = 3 * torch::randn({T, 2 * C});
        auto run = [&](bool kernel) {
          const torch::Tensor a = a0.clone().requires_grad_(true), kv = kv0.clone().requires_grad_(true);
          const torch::Tensor bias = bias0.clone().requires_grad_(true);
          torch::Tensor out;
          if (kernel) {
            out = SmallHeadAttentionRows(a, cross ? kv : torch::Tensor(), h, N, cross ? torch::Tensor() : tokens, bias,
                                         mask);
            EXPECT_TRUE(out.defined());
          } else {
            const torch::Tensor index = tokens.to(torch::kInt64);
            const torch::Tensor q_src = cross ? a : a.index_select(0, index);  // window-ordered rows
            const torch::Tensor kv_src = cross ? kv : q_src.slice(1, C, 3 * C);
            auto heads = [&](const torch::Tensor& t) { return t.reshape({B_, N, h, d}).permute({0, 2, 1, 3}); };
            const torch::Tensor o = Reference(heads(q_src.slice(1, 0, C)), heads(kv_src.slice(1, 0, C)),
                                              heads(kv_src.slice(1, C, 2 * C)), bias, mask)
                                        .permute({0, 2, 1, 3})
                                        .reshape({T, C});
            out = cross ? o : torch::zeros({T, C}).index_copy(0, index, o);
          }
          (out * grad_out).sum().backward();
          return std::vector<torch::Tensor>{out.detach(), a.grad(), cross ? kv.grad() : torch::zeros({1}), bias.grad()};
        };
        const std::vector<torch::Tensor> got = run(true), expected = run(false);
        for (size_t i = 0; i < got.size(); ++i) {
          ASSERT_TRUE(got[i].defined()) << d << " " << i;
          const double scale = expected[i].abs().max().item<double>();
          if (cross || i != 2) {  // (kv's gradient: cross-attention only)
            EXPECT_GT(scale, 0) << d << " " << i;
          }
          EXPECT_LE((got[i] - expected[i]).abs().max().item<double>(), 2e-5 * scale)
              << "d " << d << " cross " << cross << " output " << i << " N " << N << " AVX-512 "
              << SmallHeadAttentionUsesAvx512(N);
        }
      }
    }
  }
}

// The network's depth with the kernel, at either width, equals the flash
// kernel's (the tiny preset's heads: 8 channels in WET and in the Cost
// Transformer; windows of 64 and 32 tokens, so AVX-512 where the CPU has it).
TEST(SmallHeadAttention, NetworkDepthUnchanged) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  SetSmallHeadAttention(false);
  const WtMvsNetOutput flash = testing::TinyNetworkOutput();
  SetSmallHeadAttention(true);
  for (const bool avx512 : {false, true}) {
    const Avx512Allowed width(avx512);
    const WtMvsNetOutput kernel = testing::TinyNetworkOutput();
    const torch::Tensor rel = (kernel.depth - flash.depth).abs() / flash.depth;
    EXPECT_LT(rel.max().item<double>(), 1e-4) << "AVX-512 " << SmallHeadAttentionUsesAvx512(64);
    EXPECT_LT((kernel.stages[2].prob - flash.stages[2].prob).abs().max().item<double>(), 1e-4)
        << "AVX-512 " << SmallHeadAttentionUsesAvx512(64);
  }
}

// AVX-512 runs where the CPU has it and N is a multiple of 16, unless switched off.
TEST(SmallHeadAttention, PicksAvx512WhereItCan) {
  EXPECT_EQ(SmallHeadAttentionUsesAvx512(48), CpuHasAvx512F());
  EXPECT_EQ(SmallHeadAttentionUsesAvx512(160), CpuHasAvx512F());
  EXPECT_FALSE(SmallHeadAttentionUsesAvx512(40));
  {
    const Avx512Allowed width(false);
    EXPECT_FALSE(SmallHeadAttentionUsesAvx512(48));
  }
  EXPECT_EQ(SmallHeadAttentionUsesAvx512(48), CpuHasAvx512F());
}

TEST(SmallHeadAttention, DeclinesWhatItDoesNotCover) {
  torch::NoGradGuard no_grad;
  const torch::Tensor q = torch::randn({2, 2, 40, 32});  // 32 channels a head
  EXPECT_FALSE(SmallHeadAttention(q, q, q, {}, {}).defined());
  const torch::Tensor odd = torch::randn({2, 2, 36, 4});  // N not a multiple of 8
  EXPECT_FALSE(SmallHeadAttention(odd, odd, odd, {}, {}).defined());
  const torch::Tensor wide = torch::randn({2, 2, 40, 4}, torch::kFloat64);
  EXPECT_FALSE(SmallHeadAttention(wide, wide, wide, {}, {}).defined());
  EXPECT_FALSE(SmallHeadAttentionCovers(2, 12, 40, torch::kFloat32));  // 6 channels a head
  EXPECT_FALSE(SmallHeadAttentionCovers(2, 8, 40, torch::kFloat64));
  EXPECT_EQ(SmallHeadAttentionCovers(2, 8, 40, torch::kFloat32), CpuHasAvx2Fma());
  SetSmallHeadAttention(false);
  EXPECT_FALSE(SmallHeadAttentionCovers(2, 8, 40, torch::kFloat32));
  const torch::Tensor fits = torch::randn({2, 2, 40, 4});
  EXPECT_FALSE(SmallHeadAttention(fits, fits, fits, {}, {}).defined());
  SetSmallHeadAttention(true);
  torch::GradMode::set_enabled(true);  // training: differentiable
  const torch::Tensor trained = fits.clone().requires_grad_(true);
  const torch::Tensor out = SmallHeadAttention(trained, trained, trained, {}, {});
  ASSERT_TRUE(out.defined());
  EXPECT_TRUE(out.requires_grad());
}

// A training step's gradients with the kernel and its backward equal the
// explicit product's (the tiny preset's heads: 8 channels).
TEST(SmallHeadAttention, NetworkGradientsUnchanged) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: the kernel declines";
  const std::vector<torch::Tensor> kernel = testing::TinyNetworkGradients();
  SetSmallHeadAttention(false);
  const std::vector<torch::Tensor> reference = testing::TinyNetworkGradients();
  SetSmallHeadAttention(true);
  std::string why;
  EXPECT_TRUE(testing::GradientsAgree(kernel, reference, 1e-4, &why)) << why;
}

}  // namespace
}  // namespace wtmvs::model
