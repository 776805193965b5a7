#include "model/synth/scene.h"

#include <gtest/gtest.h>

namespace wtmvs::synth {
namespace {

Scene OneOfEach() {
  Scene scene;
  Primitive ground;
  ground.size = Eigen::Vector3d(3, 3, 0);
  Primitive sphere;
  sphere.type = Primitive::Type::kSphere;
  sphere.center = Eigen::Vector3d(1, 0, 0.5);
  sphere.size = Eigen::Vector3d(0.5, 0.5, 0.5);
  Primitive box;
  box.type = Primitive::Type::kBox;
  box.center = Eigen::Vector3d(-1, 0, 0.4);
  box.size = Eigen::Vector3d(0.3, 0.2, 0.4);
  box.yaw = M_PI / 2;  // x and y extents swap
  scene.primitives = {ground, sphere, box};
  return scene;
}

TEST(Scene, RayHitsAreExact) {
  const Scene scene = OneOfEach();
  const auto ground = scene.Intersect(Eigen::Vector3d(0, 2, 5), Eigen::Vector3d(0, 0, -1));
  ASSERT_TRUE(ground);
  EXPECT_DOUBLE_EQ(ground->t, 5);
  EXPECT_EQ(ground->primitive, 0);
  EXPECT_EQ(ground->normal, Eigen::Vector3d::UnitZ());
  const auto sphere = scene.Intersect(Eigen::Vector3d(1, 0, 5), Eigen::Vector3d(0, 0, -1));
  ASSERT_TRUE(sphere);
  EXPECT_DOUBLE_EQ(sphere->t, 4);  // top of the sphere at z = 1
  EXPECT_EQ(sphere->primitive, 1);
  // Box rotated by 90 degrees: its half extent along world x is 0.2.
  const auto box = scene.Intersect(Eigen::Vector3d(-3, 0, 0.2), Eigen::Vector3d(1, 0, 0));
  ASSERT_TRUE(box);
  EXPECT_NEAR(box->t, 3 - 1 - 0.2, 1e-12);
  EXPECT_TRUE(box->normal.isApprox(Eigen::Vector3d(-1, 0, 0), 1e-12));
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0, 0, 1)));
}

TEST(Scene, DistanceIsZeroOnSurfacesAndEuclideanOff) {
  const Scene scene = OneOfEach();
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(0, 2, 0)), 0, 1e-12);
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(1, 0, 1)), 0, 1e-12);
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(0, 2, 0.25)), 0.25, 1e-12);
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(-1, 0.3, 0.4)), 0, 1e-12);  // rotated: y extent 0.3
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(-1, 0.2, 0.4)), 0.1, 1e-12);  // inside
  const auto hit = scene.Intersect(Eigen::Vector3d(0.3, -2, 3), Eigen::Vector3d(0.2, 0.5, -0.8).normalized());
  ASSERT_TRUE(hit);
  EXPECT_NEAR(scene.Distance(hit->point), 0, 1e-9);
}

TEST(Scene, ObjectScenesAreDeterministicAndTextured) {
  const Scene a = MakeObjectScene(7), b = MakeObjectScene(7), c = MakeObjectScene(8);
  ASSERT_EQ(a.primitives.size(), b.primitives.size());
  EXPECT_EQ(a.primitives[1].center, b.primitives[1].center);
  EXPECT_NE(a.primitives[1].center, c.primitives[1].center);
  Hit h1, h2;
  h1.primitive = h2.primitive = 0;
  h1.point = Eigen::Vector3d(0.1, 0.2, 0);
  h2.point = Eigen::Vector3d(0.13, 0.2, 0);
  EXPECT_GT((a.Albedo(h1) - a.Albedo(h2)).norm(), 1e-3);
}

}  // namespace
}  // namespace wtmvs::synth
