#include "model/synth/renderer.h"

#include <cmath>

#include <gtest/gtest.h>

namespace wtmvs::synth {
namespace {

TEST(Renderer, GroundTruthDepthOfATiltedPlaneIsExactToFloatPrecision) {
  Scene scene;
  Primitive ground;
  ground.size = Eigen::Vector3d(100, 100, 0);
  scene.primitives.push_back(ground);
  bridge::MvsCamera camera;
  camera.width = 64;
  camera.height = 48;
  camera.K << 50, 0, 31.5, 0, 55, 23.75, 0, 0, 1;
  // Camera 3 units above the plane, looking down and tilted 30 degrees.
  const double a = M_PI / 6;
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, -std::cos(a), std::sin(a), 0, -std::sin(a), -std::cos(a);
  camera.R = R;
  const Eigen::Vector3d center(0.2, -0.1, 3);
  camera.t = -R * center;
  const RenderedView view = Render(scene, camera, RenderOptions());
  // Analytic depth of plane z = 0: X = C + s d with d = R^T K^-1 (c, r, 1);
  // z_cam = s because the third row of K^-1 (c, r, 1) is 1.
  double max_rel = 0;
  for (int r = 0; r < 48; ++r) {
    for (int c = 0; c < 64; ++c) {
      const Eigen::Vector3d d = R.transpose() * (camera.K.inverse() * Eigen::Vector3d(c, r, 1));
      const double expected = -center.z() / d.z();
      ASSERT_GT(expected, 0);
      max_rel = std::max(max_rel, std::abs(view.depth.At(r, c) - expected) / expected);
      // Normal (0,0,1) world in camera frame, facing the camera.
      EXPECT_NEAR(view.normal.At(r, c, 1), R(1, 2), 1e-6);
      EXPECT_NEAR(view.normal.At(r, c, 2), R(2, 2), 1e-6);
    }
  }
  EXPECT_LT(max_rel, 1.2e-7);  // float32 rounding only
}

TEST(Renderer, EmptyPixelsHaveZeroDepthAndNormal) {
  Scene scene;
  Primitive sphere;
  sphere.type = Primitive::Type::kSphere;
  sphere.center = Eigen::Vector3d(0, 0, 5);
  sphere.size = Eigen::Vector3d(0.5, 0.5, 0.5);
  scene.primitives.push_back(sphere);
  bridge::MvsCamera camera;
  camera.width = 32;
  camera.height = 32;
  camera.K << 30, 0, 16, 0, 30, 16, 0, 0, 1;
  const RenderedView view = Render(scene, camera, RenderOptions());
  EXPECT_EQ(view.depth.At(0, 0), 0.f);
  EXPECT_EQ(view.normal.At(0, 0, 2), 0.f);
  EXPECT_NEAR(view.depth.At(16, 16), 4.5f, 1e-5);
  EXPECT_NEAR(view.normal.At(16, 16, 2), -1.f, 1e-5);  // facing the camera
}

// Mean absolute horizontal gradient of channel 0.
double Sharpness(const bridge::RgbImage& image) {
  double total = 0;
  for (int r = 0; r < image.height; ++r) {
    for (int c = 1; c < image.width; ++c) {
      total += std::abs(image.data[r * image.width + c] - image.data[r * image.width + c - 1]);
    }
  }
  return total / (image.height * (image.width - 1));
}

bridge::MvsCamera LookDown(int size) {
  bridge::MvsCamera camera;
  camera.width = camera.height = size;
  camera.K << size, 0, size / 2.0, 0, size, size / 2.0, 0, 0, 1;
  camera.R << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // looking down -z
  camera.t = -camera.R * Eigen::Vector3d(0, 0, 3);
  return camera;
}

TEST(Renderer, BlurSoftensTheImageButNotTheDepth) {
  const Scene scene = MakeObjectScene(5);
  const bridge::MvsCamera camera = LookDown(48);
  RenderOptions sharp, blurred;
  blurred.blur_sigma = 1.0;
  const RenderedView a = Render(scene, camera, sharp), b = Render(scene, camera, blurred);
  EXPECT_LT(Sharpness(b.image), 0.8 * Sharpness(a.image));
  EXPECT_EQ(a.depth.data, b.depth.data);
}

TEST(Renderer, SpecularSurfacesHaveHighlights) {
  Scene scene;
  Primitive ground;
  ground.size = Eigen::Vector3d(10, 10, 0);
  ground.material.contrast = 0.0;  // uniform: only shading varies
  scene.primitives = {ground};
  const bridge::MvsCamera camera = LookDown(48);
  RenderOptions options;
  options.light_dir = Eigen::Vector3d(0, 0, 1);
  const RenderedView matte = Render(scene, camera, options);
  scene.primitives[0].material.specular = 0.5;
  scene.primitives[0].material.shininess = 50;
  const RenderedView glossy = Render(scene, camera, options);
  const size_t centre = 24 * 48 + 24, corner = 0;
  // Matte: uniform. Glossy: the highlight sits where the mirror direction
  // meets the camera (the image centre) and fades towards the corner.
  EXPECT_NEAR(matte.image.data[centre], matte.image.data[corner], 1e-3);
  EXPECT_GT(glossy.image.data[centre], matte.image.data[centre] + 0.2);
  EXPECT_GT(glossy.image.data[centre], glossy.image.data[corner] + 0.1);
}

}  // namespace
}  // namespace wtmvs::synth
