#include "model/functional/views.h"

#include <gtest/gtest.h>

namespace wtmvs::model {
namespace {

TEST(SliceOrSelf, IsTheTensorItselfWhenItKeepsEverything) {
  const torch::Tensor t = torch::randn({2, 5, 3}, torch::requires_grad());
  EXPECT_TRUE(SliceOrSelf(t, 1, 0, 5).is_same(t));
  EXPECT_TRUE(Crop(t, 1, {5, 3}).is_same(t));
  const torch::Tensor part = SliceOrSelf(t, 1, 0, 3);
  EXPECT_TRUE(torch::equal(part, t.slice(1, 0, 3)));
  EXPECT_TRUE(torch::equal(SliceOrSelf(t, 1, 2, 5), t.slice(1, 2, 5)));
  EXPECT_TRUE(torch::equal(Crop(t, 1, {4, 2}), t.slice(1, 0, 4).slice(2, 0, 2)));
  // Both take the gradient as a slice does.
  const torch::Tensor grad = torch::autograd::grad({(part * 2).sum() + Crop(t, 2, {3}).sum()}, {t})[0];
  torch::Tensor expected = torch::ones({2, 5, 3});
  expected.slice(1, 0, 3).add_(2);
  EXPECT_TRUE(torch::equal(grad, expected));
}

// f [B V, C, h, w] with B = 2, V = 3: view v is rows v and 3 + v.
torch::Tensor Batch(torch::MemoryFormat format) {
  torch::manual_seed(5);
  return torch::randn({6, 4, 5, 7}).contiguous(format).requires_grad_(true);
}

TEST(SplitViews, AreTheRowsOfEachView) {
  const torch::Tensor f = Batch(torch::MemoryFormat::Contiguous);
  const std::vector<torch::Tensor> views = SplitViews(f, 3);
  ASSERT_EQ(views.size(), 3u);
  for (int64_t v = 0; v < 3; ++v) {
    ASSERT_EQ(views[v].sizes(), torch::IntArrayRef({2, 4, 5, 7}));
    EXPECT_TRUE(torch::equal(views[v][0], f[v]));
    EXPECT_TRUE(torch::equal(views[v][1], f[3 + v]));
  }
}

// The gradient equals select's, a view without one contributing zeros, and
// keeps f's layout (select's backward makes it channels-first).
TEST(SplitViews, GradientEqualsSelectsInFsLayout) {
  for (const auto format : {torch::MemoryFormat::Contiguous, torch::MemoryFormat::ChannelsLast}) {
    const torch::Tensor f = Batch(format);
    const torch::Tensor w0 = torch::randn({2, 4, 5, 7}), w2 = torch::randn({2, 4, 5, 7});
    const std::vector<torch::Tensor> views = SplitViews(f, 3);
    const torch::Tensor grad = torch::autograd::grad({(views[0] * w0).sum() + (views[2] * w2).sum()}, {f})[0];

    const torch::Tensor g = f.detach().clone().requires_grad_(true);
    const torch::Tensor g5 = g.view({2, 3, 4, 5, 7});
    const torch::Tensor expected =
        torch::autograd::grad({(g5.select(1, 0) * w0).sum() + (g5.select(1, 2) * w2).sum()}, {g})[0];
    EXPECT_TRUE(torch::equal(grad, expected));
    EXPECT_TRUE(grad.is_contiguous(format));
  }
}

TEST(SplitViews, RejectsABatchThatIsNotWholeViews) {
  EXPECT_THROW(SplitViews(torch::zeros({5, 4, 5, 7}), 3), c10::Error);
}

}  // namespace
}  // namespace wtmvs::model
