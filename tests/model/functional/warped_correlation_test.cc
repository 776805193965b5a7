#include "model/functional/warped_correlation.h"

#include <gtest/gtest.h>

#include "model/functional/warping.h"
#include "model/wtmvsnet.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// Restores the process-wide switch however a test ends.
struct FusedSwitch {
  explicit FusedSwitch(bool on) { SetFusedWarpCorrelation(on); }
  ~FusedSwitch() { SetFusedWarpCorrelation(true); }
};

// A rotated and translated source camera; hypotheses from behind the source
// camera to far away, so that some points fall outside its image.
struct Case {
  torch::Tensor ref, src, ref_proj, src_proj, depth;
};

Case MakeCase(int64_t C, int64_t D, int64_t H, int64_t W, int64_t Hs, int64_t Ws) {
  torch::manual_seed(3);
  Case c;
  c.ref = torch::randn({1, C, H, W});
  c.src = torch::randn({1, C, Hs, Ws});
  const torch::Tensor K = torch::tensor({0.9 * W, 0.0, W / 2.0, 0.0, 0.9 * W, H / 2.0, 0.0, 0.0, 1.0}).view({1, 3, 3});
  const torch::Tensor Ks = torch::tensor({0.9 * Ws, 0.0, Ws / 2.0, 0.0, 0.9 * Ws, Hs / 2.0, 0.0, 0.0, 1.0}).view({1, 3, 3});
  const double a = -0.35;  // ~20 degrees about y, turned back towards the scene
  torch::Tensor E = torch::eye(4).unsqueeze(0);
  E[0][0][0] = std::cos(a);
  E[0][0][2] = -std::sin(a);
  E[0][2][0] = std::sin(a);
  E[0][2][2] = std::cos(a);
  E[0][0][3] = -1.2;
  E[0][2][3] = 0.3;
  c.ref_proj = ProjectionMatrix(K.to(torch::kFloat32), torch::eye(4).unsqueeze(0));
  c.src_proj = ProjectionMatrix(Ks.to(torch::kFloat32), E.to(torch::kFloat32));
  c.depth = InitialHypotheses(torch::tensor({0.2f}), torch::tensor({12.f}), D, H, W, DepthSampling::kInverse);
  c.depth = c.depth + 0.05 * torch::rand({1, D, H, W});  // per-pixel hypotheses, as later stages have
  return c;
}

TEST(WarpedGroupCorrelation, FusedKernelEqualsWarpThenCorrelate) {
  torch::NoGradGuard no_grad;
  for (const auto& [C, G] : {std::pair<int64_t, int64_t>{8, 8}, {16, 8}, {32, 4}}) {
    const Case c = MakeCase(C, 11, 23, 37, 29, 31);
    ASSERT_TRUE(UsesFusedWarpCorrelation(c.ref, c.src));
    torch::Tensor valid_fused, valid_ref;
    const torch::Tensor fused = WarpedGroupCorrelation(c.ref, c.src, c.src_proj, c.ref_proj, c.depth, G, &valid_fused);
    torch::Tensor reference;
    {
      FusedSwitch off(false);
      ASSERT_FALSE(UsesFusedWarpCorrelation(c.ref, c.src));
      reference = WarpedGroupCorrelation(c.ref, c.src, c.src_proj, c.ref_proj, c.depth, G, &valid_ref);
    }
    ASSERT_EQ(fused.sizes(), torch::IntArrayRef({1, G, 11, 23, 37}));
    EXPECT_TRUE(torch::equal(valid_fused, valid_ref));
    const double frac_valid = valid_ref.mean().item<double>();
    EXPECT_GT(frac_valid, 0.1);  // both inside and outside the source image are covered
    EXPECT_LT(frac_valid, 0.9);
    const double scale = reference.abs().max().item<double>();
    EXPECT_LT((fused - reference).abs().max().item<double>(), 1e-4 * scale) << "C " << C << " G " << G;
    EXPECT_TRUE(torch::isfinite(fused).all().item<bool>());
  }
}

TEST(WarpedGroupCorrelation, TrainingKeepsTheDifferentiablePath) {
  const Case c = MakeCase(8, 4, 9, 11, 9, 11);
  const torch::Tensor src = c.src.clone().requires_grad_(true);
  EXPECT_FALSE(UsesFusedWarpCorrelation(c.ref, src));
  WarpedGroupCorrelation(c.ref, src, c.src_proj, c.ref_proj, c.depth, 4).sum().backward();
  ASSERT_TRUE(src.grad().defined());
  EXPECT_GT(src.grad().abs().sum().item<double>(), 0);
}

// The network's depth with the fused kernel equals the unfused path's.
TEST(WarpedGroupCorrelation, NetworkDepthUnchanged) {
  torch::manual_seed(5);
  WtMvsNet net(WtMvsNetOptions::Tiny());
  net->eval();
  torch::NoGradGuard no_grad;
  const testing::SyntheticBatch batch = testing::MakeSyntheticBatch(3, 64, 80);
  const auto fused = net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  WtMvsNetOutput reference;
  {
    FusedSwitch off(false);
    reference = net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  }
  const torch::Tensor rel = (fused.depth - reference.depth).abs() / reference.depth;
  EXPECT_LT(rel.max().item<double>(), 1e-4);
  EXPECT_LT((fused.stages[0].prob - reference.stages[0].prob).abs().max().item<double>(), 1e-4);
}

}  // namespace
}  // namespace wtmvs::model
