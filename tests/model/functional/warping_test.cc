#include "model/functional/warping.h"

#include <gtest/gtest.h>

namespace wtmvs::model {
namespace {

// A smooth texture on the plane z = z0 of the reference frame.
torch::Tensor Texture(const torch::Tensor& X, const torch::Tensor& Y) {
  return torch::stack({torch::sin(3 * X) + torch::cos(2 * Y), torch::cos(4 * X + 1.5 * Y)});
}

TEST(HomographyWarp, SourceWarpedAtTheTrueDepthMatchesTheReference) {
  const int64_t H = 40, W = 48;
  const double f = 50, cx = 23.5, cy = 19.5, z0 = 4.0, baseline = 0.5;
  torch::Tensor K = torch::tensor({f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0}).view({1, 3, 3});
  torch::Tensor E_ref = torch::eye(4).unsqueeze(0);
  torch::Tensor E_src = torch::eye(4).unsqueeze(0);
  E_src[0][0][3] = -baseline;  // source centre at x = +baseline
  const torch::Tensor ys = torch::arange(H, torch::kFloat64).view({H, 1}).expand({H, W});
  const torch::Tensor xs = torch::arange(W, torch::kFloat64).view({1, W}).expand({H, W});
  const torch::Tensor ref = Texture((xs - cx) / f * z0, (ys - cy) / f * z0).unsqueeze(0).to(torch::kFloat32);
  const torch::Tensor src =
      Texture((xs - cx) / f * z0 + baseline, (ys - cy) / f * z0).unsqueeze(0).to(torch::kFloat32);
  const torch::Tensor ref_proj = ProjectionMatrix(K.to(torch::kFloat32), E_ref);
  const torch::Tensor src_proj = ProjectionMatrix(K.to(torch::kFloat32), E_src);

  const torch::Tensor depths = torch::tensor({z0, z0 * 1.3}, torch::kFloat32).view({1, 2, 1, 1}).expand({1, 2, H, W});
  torch::Tensor valid;
  const torch::Tensor warped = HomographyWarp(src, src_proj, ref_proj, depths, &valid);  // [1, 2, 2, H, W]
  ASSERT_EQ(warped.sizes(), torch::IntArrayRef({1, 2, 2, H, W}));
  // Disparity f * b / z0 = 6.25 px: the left border of the reference has no source.
  EXPECT_EQ(valid[0][0][10][0].item<float>(), 0.f);
  EXPECT_EQ(valid[0][0][10][W - 1].item<float>(), 1.f);
  const torch::Tensor m = valid[0][0] * valid[0][1];
  auto error = [&](int d) { return ((warped[0].select(1, d) - ref[0]).abs() * m).sum().item<double>() / m.sum().item<double>() / 2; };
  const double at_true = error(0), at_wrong = error(1);
  EXPECT_LT(at_true, 0.02);  // bilinear interpolation error only
  EXPECT_GT(at_wrong, 10 * at_true);
  EXPECT_GT(at_wrong, 0.15);
}

TEST(Projection, ScaledIntrinsicsAndPixelRoundTrip) {
  const torch::Tensor K = torch::tensor({100.f, 0.f, 60.f, 0.f, 110.f, 40.f, 0.f, 0.f, 1.f}).view({1, 3, 3});
  const torch::Tensor Kq = ScaleIntrinsics(K, 0.25);
  EXPECT_FLOAT_EQ(Kq[0][0][0].item<float>(), 25);
  EXPECT_FLOAT_EQ(Kq[0][1][2].item<float>(), 10);
  EXPECT_FLOAT_EQ(Kq[0][2][2].item<float>(), 1);
  torch::Tensor E = torch::eye(4).unsqueeze(0);
  E[0][0][3] = 0.3;
  E[0][2][3] = 0.1;
  const torch::Tensor P0 = ProjectionMatrix(K, torch::eye(4).unsqueeze(0)), P1 = ProjectionMatrix(K, E);
  const torch::Tensor xy = torch::tensor({10.f, 20.f, 55.5f, 3.f}).view({1, 2, 2});
  const torch::Tensor d = torch::tensor({2.f, 5.f}).view({1, 2});
  torch::Tensor z;
  const torch::Tensor moved = ProjectPixels(P1, P0, xy, d, &z);
  torch::Tensor z_back;
  const torch::Tensor back = ProjectPixels(P0, P1, moved, z, &z_back);
  EXPECT_TRUE(torch::allclose(back, xy, 1e-4, 1e-3));
  EXPECT_TRUE(torch::allclose(z_back, d, 1e-5, 1e-5));
  EXPECT_NEAR(z[0][0].item<float>(), 2.1f, 1e-5);
}

}  // namespace
}  // namespace wtmvs::model
