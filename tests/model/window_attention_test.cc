#include "model/window_attention.h"

#include <utility>

#include <gtest/gtest.h>
#include <torch/version.h>

#include "model/functional/cpu_features.h"
#include "model/functional/small_head_attention.h"

namespace wtmvs::model {
namespace {

TEST(WindowPartition, ReverseIsTheIdentity2DAnd3D) {
  const torch::Tensor x2 = torch::randn({2, 1, 8, 12, 5});
  const torch::Tensor w2 = WindowPartition(x2, {1, 4, 4});
  EXPECT_EQ(w2.sizes(), torch::IntArrayRef({2 * 6, 16, 5}));
  EXPECT_TRUE(torch::equal(WindowReverse(w2, {1, 4, 4}, 2, 1, 8, 12), x2));
  const torch::Tensor x3 = torch::randn({1, 4, 8, 10, 3});
  const torch::Tensor w3 = WindowPartition(x3, {2, 4, 5});
  EXPECT_EQ(w3.sizes(), torch::IntArrayRef({8, 40, 3}));
  EXPECT_TRUE(torch::equal(WindowReverse(w3, {2, 4, 5}, 1, 4, 8, 10), x3));
  // Tokens of a window are contiguous in the input: window 0 token 1 is (0, 0, 1).
  EXPECT_TRUE(torch::equal(w3[0][1], x3[0][0][0][1]));
  EXPECT_TRUE(torch::equal(w3[0][5], x3[0][0][1][0]));
  EXPECT_TRUE(torch::equal(w3[0][20], x3[0][1][0][0]));
}

// The table's rows are WindowPartition(roll(x, -shift)) of the grid's rows,
// a permutation of them.
TEST(WindowTokens, GathersThePartitionOfTheRolledGrid) {
  const torch::Tensor x = torch::randn({2, 4, 8, 10, 3});
  for (const Window3 shift : {Window3{0, 0, 0}, Window3{1, 2, 5}}) {
    const torch::Tensor tokens = WindowTokens(2, 4, 8, 10, {2, 4, 5}, shift);
    ASSERT_EQ(tokens.scalar_type(), torch::kInt32);
    const torch::Tensor gathered = x.reshape({-1, 3}).index_select(0, tokens.to(torch::kInt64));
    const torch::Tensor rolled = torch::roll(x, {-shift[0], -shift[1], -shift[2]}, {1, 2, 3});
    EXPECT_TRUE(torch::equal(gathered, WindowPartition(rolled, {2, 4, 5}).reshape({-1, 3})));
    EXPECT_TRUE(torch::equal(std::get<0>(tokens.sort()), torch::arange(tokens.numel(), torch::kInt32)));
  }
}

TEST(RelativePositionIndex, MatchesABruteForceFormulation) {
  for (const Window3 win : {Window3{1, 4, 4}, Window3{2, 3, 5}}) {
    const Window3 table{win[0] + 1, win[1] + 2, win[2]};  // a larger table (clipped window)
    const torch::Tensor index = RelativePositionIndex(win, table);
    // Brute force through coordinate tensors, as Swin builds it.
    const torch::Tensor coords = torch::stack(torch::meshgrid({torch::arange(win[0]), torch::arange(win[1]),
                                                                torch::arange(win[2])}, "ij"))
                                     .flatten(1);  // [3, N]
    torch::Tensor rel = (coords.unsqueeze(2) - coords.unsqueeze(1)).permute({1, 2, 0});  // [N, N, 3]
    rel.select(2, 0).add_(table[0] - 1).mul_((2 * table[1] - 1) * (2 * table[2] - 1));
    rel.select(2, 1).add_(table[1] - 1).mul_(2 * table[2] - 1);
    rel.select(2, 2).add_(table[2] - 1);
    EXPECT_TRUE(torch::equal(index, rel.sum(-1)));
    EXPECT_EQ(index.max().item<int64_t>() < (2 * table[0] - 1) * (2 * table[1] - 1) * (2 * table[2] - 1), true);
  }
}

TEST(ShiftedWindowMask, SeparatesRegions) {
  // 1 x 8 x 8 with 4 x 4 windows shifted by 2: the last window holds 4 regions.
  const torch::Tensor mask = ShiftedWindowMask(1, 8, 8, {1, 4, 4}, {0, 2, 2}, torch::kFloat32);
  ASSERT_EQ(mask.sizes(), torch::IntArrayRef({4, 16, 16}));
  EXPECT_EQ(mask[0].abs().sum().item<float>(), 0.f);  // window 0: one region
  // Window 3 (bottom right), tokens (0,0) and (0,2) lie in different regions.
  EXPECT_EQ(mask[3][0][2].item<float>(), -100.f);
  EXPECT_EQ(mask[3][0][1].item<float>(), 0.f);
  EXPECT_EQ(mask[3][0][8].item<float>(), -100.f);
  EXPECT_EQ(mask[3][0][5].item<float>(), 0.f);
  EXPECT_TRUE(torch::equal(mask, mask.transpose(1, 2)));
}

// A 3-D grid shifted along every axis: -100 exactly where two tokens of a
// window lie in different regions (each axis cut at S - window and S - shift).
TEST(ShiftedWindowMask, EqualsTheRegionsComparedPairwise) {
  const int64_t D = 4, H = 8, W = 12;
  const Window3 win = {2, 4, 4}, shift = {1, 2, 2};
  torch::Tensor labels = torch::empty({1, D, H, W, 1});
  auto part = [](int64_t i, int64_t size, int64_t w, int64_t s) { return i < size - w ? 0 : (i < size - s ? 1 : 2); };
  for (int64_t d = 0; d < D; ++d)
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x)
        labels[0][d][y][x][0] = (part(d, D, 2, 1) * 3 + part(y, H, 4, 2)) * 3 + part(x, W, 4, 2);
  const torch::Tensor regions = WindowPartition(labels, win).squeeze(-1);  // [nW, N]
  const torch::Tensor expected = (regions.unsqueeze(1) != regions.unsqueeze(2)).to(torch::kFloat32) * -100.f;
  const torch::Tensor mask = ShiftedWindowMask(D, H, W, win, shift, torch::kFloat32);
  EXPECT_TRUE(torch::equal(mask, expected));
  EXPECT_GT(mask.eq(-100.f).sum().item<int64_t>(), 0);
  EXPECT_EQ(ShiftedWindowMask(D, H, W, win, shift, torch::kFloat64).scalar_type(), torch::kFloat64);
}

TEST(EffectiveWindow, ClipsAndDropsShifts) {
  Window3 win, shift;
  EffectiveWindow({1, 6, 40}, {2, 8, 10}, {1, 4, 5}, &win, &shift);
  EXPECT_EQ(win, (Window3{1, 6, 10}));
  EXPECT_EQ(shift, (Window3{0, 0, 5}));
}

TEST(WindowAttentionCore, ChunkedEqualsUnchunked) {
  torch::NoGradGuard no_grad;
  const torch::Tensor q = torch::randn({8, 2, 16, 4}), k = torch::randn({8, 2, 16, 4}), v = torch::randn({8, 2, 16, 4});
  const torch::Tensor bias = torch::randn({2, 16, 16});
  const torch::Tensor mask = ShiftedWindowMask(1, 8, 8, {1, 4, 4}, {0, 2, 2}, torch::kFloat32);
  const torch::Tensor all = WindowAttentionCore(q, k, v, bias, mask, 0);
  EXPECT_TRUE(torch::allclose(WindowAttentionCore(q, k, v, bias, mask, 1), all, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(WindowAttentionCore(q, k, v, bias, mask, 3), all, 1e-5, 1e-6));
}

// The fused inference path (LibTorch >= 2) equals the explicit softmax, with
// bias and mask, bias only, and neither.
TEST(WindowAttentionCore, FusedEqualsExplicit) {
#if TORCH_VERSION_MAJOR < 2
  GTEST_SKIP() << "LibTorch 1.x has no scaled_dot_product_attention: both paths are the explicit one";
#endif
  torch::NoGradGuard no_grad;
  torch::manual_seed(4);
  const torch::Tensor q = torch::randn({8, 2, 16, 4}), k = torch::randn({8, 2, 16, 4}), v = torch::randn({8, 2, 16, 4});
  const torch::Tensor bias = torch::randn({2, 16, 16});
  const torch::Tensor mask = ShiftedWindowMask(1, 8, 8, {1, 4, 4}, {0, 2, 2}, torch::kFloat32);
  const torch::Tensor none;
  for (const auto& [b, m] : {std::pair{bias, mask}, std::pair{bias, none}, std::pair{none, none}}) {
    const torch::Tensor fused = WindowAttentionCore(q, k, v, b, m, 4);
    SetFusedAttention(false);
    const torch::Tensor plain = WindowAttentionCore(q, k, v, b, m, 4);
    SetFusedAttention(true);
    EXPECT_TRUE(torch::allclose(fused, plain, 1e-5, 1e-5));
  }
}

TEST(SwinBlock, AnySizeKeepsTheShape) {
  for (bool shifted : {false, true}) {
    SwinBlock block(SwinBlockOptions(8, 2, {2, 4, 5}).shifted(shifted));
    for (const auto& size : std::vector<std::vector<int64_t>>{{1, 3, 7, 11, 8}, {2, 1, 4, 5, 8}, {1, 5, 9, 13, 8}}) {
      const torch::Tensor x = torch::randn(size);
      const torch::Tensor y = block->forward(x);
      EXPECT_EQ(y.sizes(), x.sizes());
      EXPECT_TRUE(torch::isfinite(y).all().item<bool>());
    }
  }
}

// Where the small-head kernel takes the block, it gathers the shifted
// windows through WindowTokens: output and gradients equal the roll /
// partition path's (the kernel switched off: explicit attention).
TEST(SwinBlock, TokenTableEqualsThePartitionPath) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: one path only";
  torch::manual_seed(3);
  for (const bool shifted : {false, true}) {
    SwinBlock block(SwinBlockOptions(16, 2, {2, 4, 5}).shifted(shifted));
    const torch::Tensor x0 = torch::randn({1, 4, 8, 10, 16}), grad = torch::randn({1, 4, 8, 10, 16});
    auto run = [&](bool kernel) {
      SetSmallHeadAttention(kernel);
      block->zero_grad();
      const torch::Tensor x = x0.clone().requires_grad_(true);
      const torch::Tensor y = block->forward(x);
      (y * grad).sum().backward();
      SetSmallHeadAttention(true);
      std::vector<torch::Tensor> out{y.detach(), x.grad()};
      for (const auto& p : block->parameters()) out.push_back(p.grad().clone());
      return out;
    };
    const std::vector<torch::Tensor> got = run(true), expected = run(false);
    ASSERT_EQ(got.size(), expected.size());
    for (size_t i = 0; i < got.size(); ++i) {
      const double scale = expected[i].abs().max().item<double>();
      EXPECT_LT((got[i] - expected[i]).abs().max().item<double>(), 1e-4 * scale + 1e-7)
          << "shifted " << shifted << " tensor " << i;
    }
  }
}

TEST(SwinBlock, ShiftedWindowsMixAcrossWindowBorders) {
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({1, 1, 8, 8, 4});
  torch::Tensor x2 = x.clone();
  x2[0][0][2][2][0] += 5;  // one channel (LayerNorm cancels a uniform change); window 0 unshifted, shifted window (2..5, 2..5)
  SwinBlock plain(SwinBlockOptions(4, 1, {1, 4, 4}));
  SwinBlock shifted(SwinBlockOptions(4, 1, {1, 4, 4}).shifted(true));
  const torch::Tensor d_plain = (plain->forward(x2) - plain->forward(x)).abs().sum(-1)[0][0];
  const torch::Tensor d_shift = (shifted->forward(x2) - shifted->forward(x)).abs().sum(-1)[0][0];
  EXPECT_GT(d_plain[3][3].item<float>(), 0.f);
  EXPECT_EQ(d_plain[5][5].item<float>(), 0.f);  // another window
  EXPECT_GT(d_shift[5][5].item<float>(), 0.f);  // same shifted window
  EXPECT_EQ(d_shift[0][0].item<float>(), 0.f);  // another shifted window
}

TEST(AddMlp, ChunkedInPlaceAtInferenceEqualsTheResidualSum) {
  torch::manual_seed(2);
  torch::nn::LayerNorm norm(torch::nn::LayerNormOptions({6}));
  torch::nn::Linear fc1(6, 24), fc2(24, 6);
  // More tokens than one chunk (2^21 hidden values / 24 = 87381 rows).
  const torch::Tensor x = torch::randn({3, 50000, 6});
  const torch::Tensor expected = x + fc2(torch::gelu(fc1(norm(x))));
  torch::Tensor fresh = x.clone();
  torch::Tensor out;
  {
    torch::NoGradGuard no_grad;
    out = AddMlp(fresh, norm, fc1, fc2);
  }
  EXPECT_EQ(out.data_ptr(), fresh.data_ptr());  // written into the tensor handed over
  EXPECT_TRUE(torch::allclose(out, expected.detach(), 1e-5, 1e-6));
  // With autograd: out of place, and gradients reach the MLP.
  const torch::Tensor y = AddMlp(x, norm, fc1, fc2);
  EXPECT_NE(y.data_ptr(), x.data_ptr());
  const torch::Tensor grad = torch::randn(x.sizes());
  (y * grad).sum().backward();
  EXPECT_TRUE(fc1->weight.grad().defined());
  // The gradients (GELU recomputed in the backward) equal the plain
  // expression's, for the input and every parameter.
  const torch::Tensor xs = x.slice(1, 0, 300).clone().requires_grad_(true);
  auto grads_of = [&](bool add_mlp) {
    for (auto& p : {norm->weight, norm->bias, fc1->weight, fc1->bias, fc2->weight, fc2->bias}) {
      p.mutable_grad() = torch::Tensor();
    }
    xs.mutable_grad() = torch::Tensor();
    const torch::Tensor out = add_mlp ? AddMlp(xs, norm, fc1, fc2) : xs + fc2(torch::gelu(fc1(norm(xs))));
    (out * grad.slice(1, 0, 300)).sum().backward();
    std::vector<torch::Tensor> g{out.detach(), xs.grad().clone()};
    for (auto& p : {norm->weight, norm->bias, fc1->weight, fc1->bias, fc2->weight, fc2->bias}) {
      g.push_back(p.grad().clone());
    }
    return g;
  };
  const std::vector<torch::Tensor> got = grads_of(true), plain = grads_of(false);
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_TRUE(torch::allclose(got[i], plain[i], 1e-4, 1e-5)) << "tensor " << i;
  }
}

TEST(PatchMerging, HalvesSpaceAndDoublesChannels) {
  PatchMerging merge(6);
  EXPECT_EQ(merge->forward(torch::randn({2, 3, 7, 10, 6})).sizes(), torch::IntArrayRef({2, 3, 4, 5, 12}));
}

}  // namespace
}  // namespace wtmvs::model
