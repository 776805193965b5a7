#include "fusion/normals.h"

#include <cmath>

#include <gtest/gtest.h>

#include "model/synth/renderer.h"

namespace wtmvs::fusion {
namespace {

bridge::MvsCamera TiltedCamera() {
  bridge::MvsCamera camera;
  camera.width = 64;
  camera.height = 48;
  camera.K << 60, 0, 32, 0, 60, 24, 0, 0, 1;
  const double a = 0.5;
  camera.R << 1, 0, 0, 0, -std::cos(a), std::sin(a), 0, -std::sin(a), -std::cos(a);
  camera.t = -camera.R * Eigen::Vector3d(0, -1, 3);
  return camera;
}

TEST(Normals, PlaneNormalsMatchTheAnalyticNormal) {
  synth::Scene scene;
  synth::Primitive ground;
  ground.size = Eigen::Vector3d(50, 50, 0);
  scene.primitives.push_back(ground);
  const bridge::MvsCamera camera = TiltedCamera();
  const synth::RenderedView view = synth::Render(scene, camera, synth::RenderOptions());
  const bridge::Mat normals = NormalsFromDepth(view.depth, camera);
  ASSERT_EQ(normals.channels, 3);
  for (int r = 0; r < 48; ++r) {
    for (int c = 0; c < 64; ++c) {
      for (int k = 0; k < 3; ++k) {
        ASSERT_NEAR(normals.At(r, c, k), view.normal.At(r, c, k), 2e-4) << r << " " << c;
      }
    }
  }
}

TEST(Normals, InvalidPixelsGetZeroIsolatedOnesFaceTheCameraNothingIsNaN) {
  bridge::MvsCamera camera = TiltedCamera();
  bridge::Mat depth(64, 48, 1, 0.f);
  depth.At(10, 10) = 3;  // isolated
  for (int c = 20; c < 30; ++c)
    for (int r = 20; r < 30; ++r) depth.At(r, c) = 2;  // fronto-parallel patch
  depth.At(25, 25) = std::nanf("");                  // garbage in
  const bridge::Mat n = NormalsFromDepth(depth, camera);
  for (float v : n.data) EXPECT_TRUE(std::isfinite(v));
  // Isolated: the reversed viewing ray.
  const Eigen::Vector3d ray = camera.K.inverse() * Eigen::Vector3d(10, 10, 1);
  const Eigen::Vector3d iso(n.At(10, 10, 0), n.At(10, 10, 1), n.At(10, 10, 2));
  EXPECT_TRUE(iso.isApprox(-ray.normalized(), 1e-6)) << iso.transpose();
  EXPECT_EQ(n.At(0, 0, 2), 0.f);
  EXPECT_EQ(n.At(25, 25, 2), 0.f);  // NaN depth is no depth
  EXPECT_NEAR(n.At(22, 22, 2), -1.f, 1e-6);  // facing the camera
  const double norm = std::sqrt(n.At(29, 29, 0) * n.At(29, 29, 0) + n.At(29, 29, 1) * n.At(29, 29, 1) +
                                n.At(29, 29, 2) * n.At(29, 29, 2));
  EXPECT_NEAR(norm, 1.0, 1e-6);
}

TEST(Normals, EveryPixelWithDepthHasAUnitNormalFacingTheCamera) {
  bridge::MvsCamera camera = TiltedCamera();
  bridge::Mat depth(64, 48, 1, 0.f);
  // Sparse, speckled depth as a filtered map leaves it: gaps of 1-2 pixels.
  for (int r = 0; r < 48; ++r) {
    for (int c = 0; c < 64; ++c) {
      if ((r * 7 + c * 13) % 5 < 2) depth.At(r, c) = 2.0f + 0.01f * c + 0.02f * ((r * c) % 3);
    }
  }
  const bridge::Mat n = NormalsFromDepth(depth, camera);
  int with_plane = 0;
  for (int r = 0; r < 48; ++r) {
    for (int c = 0; c < 64; ++c) {
      const Eigen::Vector3d v(n.At(r, c, 0), n.At(r, c, 1), n.At(r, c, 2));
      if (!(depth.At(r, c) > 0)) {
        ASSERT_EQ(v, Eigen::Vector3d::Zero());
        continue;
      }
      ASSERT_NEAR(v.norm(), 1.0, 1e-6) << r << "," << c;
      const Eigen::Vector3d ray = camera.K.inverse() * Eigen::Vector3d(c, r, 1);
      ASSERT_LE(v.dot(ray), 0) << r << "," << c;
      with_plane += !v.isApprox(-ray.normalized(), 1e-4);
    }
  }
  EXPECT_GT(with_plane, 500);  // most pixels find a plane within the fallback radius
}

TEST(Normals, DepthEdgesAreNotSmoothedAcross) {
  bridge::MvsCamera camera = TiltedCamera();
  bridge::Mat depth(64, 48, 1, 0.f);
  for (int r = 0; r < 48; ++r)
    for (int c = 0; c < 64; ++c) depth.At(r, c) = c < 32 ? 2.f : 4.f;
  const bridge::Mat n = NormalsFromDepth(depth, camera);
  EXPECT_NEAR(n.At(20, 31, 2), -1.f, 1e-6);
  EXPECT_NEAR(n.At(20, 32, 2), -1.f, 1e-6);
}

}  // namespace
}  // namespace wtmvs::fusion
