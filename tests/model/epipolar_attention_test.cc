#include "model/epipolar_attention.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "model/functional/warping.h"

namespace wtmvs::model {
namespace {

struct Pair {
  torch::Tensor ref_proj, src_proj;
  Eigen::Matrix3d K;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

Pair MakePair() {
  Pair p;
  p.K << 40, 0, 23, 0, 42, 15, 0, 0, 1;
  p.R = Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  p.t = Eigen::Vector3d(-0.4, 0.05, 0.1);
  torch::Tensor K = torch::zeros({1, 3, 3}), E = torch::eye(4).unsqueeze(0);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      K[0][r][c] = p.K(r, c);
      E[0][r][c] = p.R(r, c);
    }
    E[0][r][3] = p.t(r);
  }
  p.ref_proj = ProjectionMatrix(K, torch::eye(4).unsqueeze(0));
  p.src_proj = ProjectionMatrix(K, E);
  return p;
}

TEST(EpipolarWindows, SourceCentreIsTheProjectedReferenceCentre) {
  const Pair p = MakePair();
  const int64_t H = 32, W = 48, w = 16;
  torch::Tensor depth = torch::full({1, H, W}, 3.0);
  depth.slice(2, 16, 32).fill_(5.0);  // window column 1 at depth 5
  const torch::Tensor centres = EpipolarWindowCentres(depth, p.ref_proj, p.src_proj, w);  // [1, 6, 2]
  ASSERT_EQ(centres.sizes(), torch::IntArrayRef({1, 6, 2}));
  for (int j = 0; j < 6; ++j) {
    const double cx = (j % 3) * w + 7.5, cy = (j / 3) * w + 7.5;
    const double d = (j % 3) == 1 ? 5.0 : 3.0;
    const Eigen::Vector3d X = d * (p.K.inverse() * Eigen::Vector3d(cx, cy, 1));
    const Eigen::Vector3d x = p.K * (p.R * X + p.t);
    EXPECT_NEAR(centres[0][j][0].item<double>(), x(0) / x(2), 1e-3) << j;
    EXPECT_NEAR(centres[0][j][1].item<double>(), x(1) / x(2), 1e-3) << j;
  }
}

TEST(EpipolarInterAttention, UpdatesOnlyCoveredSourcePixels) {
  const Pair p = MakePair();
  EpipolarInterAttention inter(EpipolarAttentionOptions(8, 2, 8));
  const torch::Tensor ref = torch::randn({1, 8, 20, 28}), src = torch::randn({1, 8, 20, 28});
  // A pure x shift: x' = x - 480 / d, i.e. 12 px to the left at d = 40.
  torch::Tensor src_proj = p.ref_proj.clone();
  src_proj[0][0][3] = -480.0;
  const torch::Tensor depth = torch::full({1, 20, 28}, 40.0);
  const torch::Tensor out = inter->forward(ref, src, p.ref_proj, src_proj, depth);
  ASSERT_EQ(out.sizes(), src.sizes());
  EXPECT_TRUE(torch::isfinite(out).all().item<bool>());
  // Reference window centres x = 3.5, 11.5, 19.5, 27.5 land at -8.5 ... 15.5:
  // the source windows cover columns up to 19, columns 20..27 keep their features.
  EXPECT_TRUE(torch::equal(out.slice(3, 20, 28), src.slice(3, 20, 28)));
  EXPECT_FALSE(torch::equal(out.slice(3, 0, 8), src.slice(3, 0, 8)));
}

TEST(Wet, KeepsShapesAndReachesEveryParameter) {
  const Pair p = MakePair();
  Wet wet(WetOptions(8, 2, 4).num_blocks(2).mlp_ratio(2));
  const torch::Tensor features = torch::randn({1, 3, 8, 10, 14}, torch::requires_grad());
  const torch::Tensor projs = torch::stack({p.ref_proj, p.src_proj, p.src_proj}, 1).squeeze(0).unsqueeze(0);
  const torch::Tensor out = wet->forward(features, projs.view({1, 3, 4, 4}), torch::full({1, 10, 14}, 3.0));
  ASSERT_EQ(out.sizes(), features.sizes());
  out.pow(2).sum().backward();
  for (const auto& param : wet->named_parameters()) {
    ASSERT_TRUE(param.value().grad().defined()) << param.key();
    EXPECT_GT(param.value().grad().abs().sum().item<double>(), 0) << param.key();
  }
}

}  // namespace
}  // namespace wtmvs::model
