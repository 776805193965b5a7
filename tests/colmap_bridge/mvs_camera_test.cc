#include "colmap_bridge/mvs_camera.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"

namespace wtmvs::bridge {
namespace {

Image PosedImage() {
  Image image;
  image.name = "a.png";
  image.qvec = RotationMatrixToQuaternion(
      Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1, 0).normalized()).toRotationMatrix());
  image.tvec = Eigen::Vector3d(0.1, -0.2, 0.5);
  return image;
}

Camera MakeCamera(const char* model, std::vector<double> params) {
  Camera camera;
  camera.camera_id = 3;
  camera.model_id = FindCameraModel(model)->id;
  camera.width = 640;
  camera.height = 480;
  camera.params = std::move(params);
  return camera;
}

TEST(MvsCamera, IntrinsicsFromEveryUndistortedPerspectiveModel) {
  const Image image = PosedImage();
  EXPECT_EQ(MakeMvsCamera(MakeCamera("SIMPLE_PINHOLE", {500, 320, 240}), image, "m").K(1, 1), 500);
  const MvsCamera pinhole = MakeMvsCamera(MakeCamera("PINHOLE", {500, 510, 320, 241}), image, "m");
  EXPECT_EQ(pinhole.K(0, 0), 500);
  EXPECT_EQ(pinhole.K(1, 1), 510);
  EXPECT_EQ(pinhole.K(0, 2), 320);  // MVS convention: no +0.5 anywhere
  EXPECT_EQ(pinhole.K(1, 2), 241);
  EXPECT_NO_THROW(MakeMvsCamera(MakeCamera("SIMPLE_RADIAL", {500, 320, 240, 0}), image, "m"));
  EXPECT_NO_THROW(MakeMvsCamera(MakeCamera("OPENCV", {500, 500, 320, 240, 0, 0, 0, 0}), image, "m"));
  EXPECT_TRUE(MakeMvsCamera(MakeCamera("PINHOLE", {1, 1, 0, 0}), image, "m").R.isApprox(image.RotationMatrix()));
}

TEST(MvsCamera, DistortedFisheyeAndSphericalAreRejectedWithAHint) {
  const Image image = PosedImage();
  for (const Camera& camera : {MakeCamera("SIMPLE_RADIAL", {500, 320, 240, 0.01}),
                               MakeCamera("OPENCV", {500, 500, 320, 240, 0, 0, 1e-4, 0}),
                               MakeCamera("OPENCV_FISHEYE", {500, 500, 320, 240, 0, 0, 0, 0}),
                               MakeCamera("EQUIRECTANGULAR", {640, 480})}) {
    try {
      MakeMvsCamera(camera, image, "sparse/");
      ADD_FAILURE() << camera.ModelName();
    } catch (const InputError& e) {
      EXPECT_EQ(e.path(), "sparse/");
      EXPECT_NE(std::string(e.what()).find("colmap image_undistorter"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find("'a.png'"), std::string::npos);
    }
  }
}

TEST(MvsCamera, ProjectUnprojectRoundTrip) {
  const MvsCamera camera = MakeMvsCamera(MakeCamera("PINHOLE", {500, 510, 320, 241}), PosedImage(), "m");
  const Eigen::Vector3d X = camera.Unproject(100.25, 33.5, 4.0);
  const Eigen::Vector3d p = camera.Project(X);
  EXPECT_NEAR(p(0), 100.25, 1e-9);
  EXPECT_NEAR(p(1), 33.5, 1e-9);
  EXPECT_NEAR(p(2), 4.0, 1e-12);
  const Eigen::Vector3d q = camera.ProjectionMatrix() * X.homogeneous();
  EXPECT_NEAR(q(0) / q(2), 100.25, 1e-9);
}

TEST(MvsCamera, RescaleIsPerAxisLikeStereoFusion) {
  const MvsCamera camera = MakeMvsCamera(MakeCamera("PINHOLE", {500, 510, 320, 240}), PosedImage(), "m");
  const MvsCamera half = camera.Rescaled(320, 120);  // 0.5 in x, 0.25 in y
  EXPECT_EQ(half.K(0, 0), 250);
  EXPECT_EQ(half.K(0, 2), 160);
  EXPECT_EQ(half.K(1, 1), 127.5);
  EXPECT_EQ(half.K(1, 2), 60);
  // The same 3D point lands at the scaled pixel coordinates.
  const Eigen::Vector3d X = camera.Unproject(200, 100, 3);
  const Eigen::Vector3d p = half.Project(X);
  EXPECT_NEAR(p(0), 100, 1e-9);
  EXPECT_NEAR(p(1), 25, 1e-9);
}

// A point seen at (row, col) in the turned view is the point seen at
// (col, width - 1 - row) in the original: the index map of rot90.
TEST(MvsCamera, QuarterTurnMatchesRot90sIndexMap) {
  const MvsCamera camera = MakeMvsCamera(MakeCamera("PINHOLE", {500, 510, 300, 200}), PosedImage(), "m");
  const MvsCamera turned = camera.QuarterTurned();
  EXPECT_EQ(turned.width, camera.height);
  EXPECT_EQ(turned.height, camera.width);
  EXPECT_NEAR((turned.Center() - camera.Center()).norm(), 0, 1e-12);
  const double row = 17, col = 410;
  const Eigen::Vector3d X = camera.Unproject(col, row, 2.5);
  const Eigen::Vector3d p = turned.Project(X);  // (col', row', depth)
  EXPECT_NEAR(p(1), camera.width - 1 - col, 1e-9);  // row' = width - 1 - col
  EXPECT_NEAR(p(0), row, 1e-9);                     // col' = row
  EXPECT_NEAR(p(2), 2.5, 1e-12);                    // depth unchanged
}

TEST(MvsCamera, BaselinesMostlyVerticalForSourcesAboveOrBelow) {
  const MvsCamera ref = MakeMvsCamera(MakeCamera("PINHOLE", {500, 500, 320, 240}), PosedImage(), "m");
  auto shifted = [&](const Eigen::Vector3d& offset) {
    MvsCamera c = ref;
    c.t = ref.t - ref.R * offset;  // centre moved by `offset` (world)
    return c;
  };
  const Eigen::Vector3d right = ref.R.transpose() * Eigen::Vector3d(1, 0.2, 0);
  const Eigen::Vector3d down = ref.R.transpose() * Eigen::Vector3d(0.1, -1, 0.3);
  const Eigen::Vector3d ahead = ref.R.transpose() * Eigen::Vector3d(0.1, 0.3, 1);
  const Eigen::Vector3d diagonal = ref.R.transpose() * Eigen::Vector3d(0.7, 1, 0);
  const MvsCamera beside = shifted(right), below = shifted(down), in_front = shifted(ahead),
                  slanted = shifted(diagonal);
  EXPECT_FALSE(BaselinesMostlyVertical(ref, {&beside}));
  EXPECT_TRUE(BaselinesMostlyVertical(ref, {&below}));
  EXPECT_FALSE(BaselinesMostlyVertical(ref, {&below, &beside, &below}));  // 2.2 |y| against 1.2 |x|: not clear enough
  EXPECT_FALSE(BaselinesMostlyVertical(ref, {&in_front}));  // a forward walk
  EXPECT_FALSE(BaselinesMostlyVertical(ref, {&slanted}));   // 45-55 deg: not clearly vertical
  EXPECT_TRUE(BaselinesMostlyVertical(ref.QuarterTurned(), {&beside}));
  EXPECT_FALSE(BaselinesMostlyVertical(ref, {}));
}

}  // namespace
}  // namespace wtmvs::bridge
