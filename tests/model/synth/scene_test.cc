#include "model/synth/scene.h"

#include <set>

#include <gtest/gtest.h>

#include "model/synth/texture_pool.h"

#include "tests/testing/testing.h"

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

TEST(Scene, HeightfieldHitsLieOnTheSurfaceWithTheAnalyticNormal) {
  const Scene scene = MakeWalkScene(3);
  const Primitive& terrain = scene.primitives[0];
  ASSERT_EQ(terrain.type, Primitive::Type::kHeightfield);
  int hits = 0;
  for (int i = 0; i < 200; ++i) {
    // Rays from eye height at y = -5, fanning out downwards and sideways.
    const Eigen::Vector3d origin(-4 + 0.04 * i, -5, 1.8);
    const Eigen::Vector3d dir = Eigen::Vector3d(0.3 * std::sin(i), 1.0, -0.05 - 0.004 * i).normalized();
    const auto hit = scene.Intersect(origin, dir);
    if (!hit || hit->primitive != 0) continue;
    ++hits;
    Eigen::Vector2d g;
    const double h = HeightfieldHeight(terrain, hit->point.x(), hit->point.y(), &g);
    ASSERT_NEAR(hit->point.z(), h, 1e-9);
    ASSERT_TRUE(hit->normal.isApprox(Eigen::Vector3d(-g.x(), -g.y(), 1).normalized(), 1e-9));
    EXPECT_NEAR(scene.Distance(hit->point), 0, 1e-9);
    // The first hit: no surface point before it along the ray.
    for (double t = 0.05; t < hit->t - 0.05; t += 0.05) {
      const Eigen::Vector3d p = origin + t * dir;
      ASSERT_GT(p.z(), HeightfieldHeight(terrain, p.x(), p.y()));
    }
  }
  EXPECT_GT(hits, 100);
}

TEST(Scene, WalkScenesAreDeterministicWithBuildingsOnTheTerrain) {
  const Scene a = MakeWalkScene(11), b = MakeWalkScene(11), c = MakeWalkScene(12);
  ASSERT_EQ(a.primitives.size(), b.primitives.size());
  EXPECT_EQ(a.primitives.back().center, b.primitives.back().center);
  EXPECT_NE(a.primitives[1].center, c.primitives[1].center);
  int boxes = 0;
  for (const auto& prim : a.primitives) {
    if (prim.type != Primitive::Type::kBox) continue;
    ++boxes;
    // The box base is below the terrain: no floating buildings.
    const double base = prim.center.z() - prim.size.z();
    EXPECT_LT(base, HeightfieldHeight(a.primitives[0], prim.center.x(), prim.center.y()));
  }
  EXPECT_GE(boxes, 5);
}

TEST(Scene, RichAppearanceUsesPhotographsLowTextureAndGloss) {
  bridge::RgbImage photo;
  photo.width = photo.height = 64;
  photo.data.resize(3 * 64 * 64);
  for (size_t i = 0; i < photo.data.size(); ++i) photo.data[i] = static_cast<float>((i * 37 % 101) / 100.0);
  int textured = 0, flat = 0, glossy = 0;
  for (uint32_t seed = 0; seed < 20; ++seed) {
    Scene scene = MakeObjectScene(seed);
    const Scene before = scene;
    ApplyRichAppearance(seed, {photo}, &scene);
    ASSERT_EQ(scene.primitives.size(), before.primitives.size());
    for (size_t i = 0; i < scene.primitives.size(); ++i) {
      const Material& m = scene.primitives[i].material;
      EXPECT_EQ(scene.primitives[i].center, before.primitives[i].center);  // geometry unchanged
      textured += m.texture == 0;
      flat += m.contrast < 0.1;
      glossy += m.specular > 0;
    }
  }
  EXPECT_GT(textured, 10);
  EXPECT_GT(flat, 3);
  EXPECT_GT(glossy, 10);
  // A photograph-textured surface takes its colours from the photograph.
  Scene scene;
  Primitive ground;
  ground.size = Eigen::Vector3d(4, 4, 0);
  ground.material.texture = 0;
  ground.material.frequency = 4.0;  // one tile per unit
  scene.primitives = {ground};
  scene.textures = {photo};
  Hit hit;
  hit.primitive = 0;
  hit.normal = Eigen::Vector3d::UnitZ();
  hit.point = Eigen::Vector3d((10 + 0.5) / 64.0, (20 + 0.5) / 64.0, 0);  // texel (10, 20) centre
  const size_t idx = 20 * 64 + 10;
  EXPECT_NEAR(scene.Albedo(hit)(0), photo.data[idx], 1e-6);
  EXPECT_NEAR(scene.Albedo(hit)(2), photo.data[2 * 64 * 64 + idx], 1e-6);
}

TEST(Scene, LowTextureShareRepaintsOnlyTheSurfacesItTakes) {
  bridge::RgbImage photo;
  photo.width = photo.height = 8;
  photo.data.assign(3 * 8 * 8, 0.5f);
  int flat_default = 0, flat_more = 0, flat_none = 0, surfaces = 0;
  for (uint32_t seed = 0; seed < 20; ++seed) {
    Scene base = MakeClutterScene(seed), more = base, none = base;
    ApplyRichAppearance(seed, {photo}, &base, PhotoMix());
    ApplyRichAppearance(seed, {photo}, &more, WithLowTextureShare(PhotoMix(), 0.5));
    ApplyRichAppearance(seed, {photo}, &none, WithLowTextureShare(PhotoMix(), 0.0));
    for (size_t i = 1; i < base.primitives.size(); ++i) {  // the first is never flat
      const Material &b = base.primitives[i].material, &m = more.primitives[i].material;
      const bool base_flat = b.contrast < 0.1, more_flat = m.contrast < 0.1;
      ++surfaces;
      flat_default += base_flat;
      flat_more += more_flat;
      flat_none += none.primitives[i].material.contrast < 0.1;
      if (base_flat) EXPECT_TRUE(more_flat) << "seed " << seed << " surface " << i;
      if (!more_flat) EXPECT_EQ(m.texture, b.texture) << "seed " << seed << " surface " << i;
      EXPECT_EQ(m.specular, b.specular);  // gloss keeps its own draws
    }
  }
  EXPECT_EQ(flat_none, 0);
  EXPECT_NEAR(static_cast<double>(flat_default) / surfaces, 0.12, 0.05);
  EXPECT_NEAR(static_cast<double>(flat_more) / surfaces, 0.5, 0.08);
  // Past the photographs' share, photographs give way too.
  EXPECT_DOUBLE_EQ(WithLowTextureShare(PhotoMix(), 0.8).photo_share, 0.2);
  EXPECT_DOUBLE_EQ(WithLowTextureShare(PhotoMix(), 0.3).photo_share, PhotoMix().photo_share);
}

TEST(Scene, LoadsTexturePhotographsFromAFolder) {
  EXPECT_TRUE(LoadTextures("/nonexistent/folder").empty());
  const std::vector<bridge::RgbImage> textures = DefaultTextures();
  if (textures.empty()) {
    if (testing::ToolsRequired()) FAIL() << "python3-skimage is required (WTMVS_REQUIRE_TOOLS)";
    GTEST_SKIP() << "python3-skimage is not installed";
  }
  EXPECT_EQ(textures.size(), 8u);
  for (const auto& t : textures) EXPECT_LE(std::max(t.width, t.height), 256);
}

TEST(Scene, RotatedCylindersAndBoxesHitExactly) {
  Scene scene;
  Primitive cylinder;
  cylinder.type = Primitive::Type::kCylinder;
  cylinder.center = Eigen::Vector3d(0, 0, 1);
  cylinder.size = Eigen::Vector3d(0.5, 0, 2);  // radius 0.5, half length 2
  cylinder.rotated = true;                     // axis along world x
  cylinder.rotation = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  scene.primitives = {cylinder};
  // From above: the side at z = 1.5, normal up.
  const auto side = scene.Intersect(Eigen::Vector3d(1.0, 0, 5), Eigen::Vector3d(0, 0, -1));
  ASSERT_TRUE(side);
  EXPECT_NEAR(side->t, 3.5, 1e-12);
  EXPECT_TRUE(side->normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  // Along the axis: the cap at x = 2.
  const auto cap = scene.Intersect(Eigen::Vector3d(6, 0.1, 1), Eigen::Vector3d(-1, 0, 0));
  ASSERT_TRUE(cap);
  EXPECT_NEAR(cap->t, 4, 1e-12);
  EXPECT_TRUE(cap->normal.isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  // Beyond the cap along x, and past the radius.
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3d(2.2, 0, 5), Eigen::Vector3d(0, 0, -1)));
  EXPECT_FALSE(scene.Intersect(Eigen::Vector3d(0, 0.6, 5), Eigen::Vector3d(0, 0, -1)));
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(0, 0, 1.5)), 0, 1e-12);
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(0, 0, 2.0)), 0.5, 1e-12);
  EXPECT_NEAR(scene.Distance(Eigen::Vector3d(2.3, 0, 1)), 0.3, 1e-12);
  // Hits of random rays on a tilted box lie on its surface.
  Primitive box;
  box.type = Primitive::Type::kBox;
  box.center = Eigen::Vector3d(0.2, -0.1, 0.3);
  box.size = Eigen::Vector3d(0.4, 0.3, 0.2);
  box.yaw = 0.3;
  box.rotated = true;
  box.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  scene.primitives = {box, cylinder};
  int hits = 0;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d origin(3 * std::cos(i), 3 * std::sin(i), 2);
    const Eigen::Vector3d dir = (Eigen::Vector3d(0.1 * std::sin(3 * i), 0.1 * std::cos(5 * i), 0.3) - origin).normalized();
    const auto hit = scene.Intersect(origin, dir);
    if (!hit) continue;
    ++hits;
    EXPECT_NEAR(scene.Distance(hit->point), 0, 1e-9);
    EXPECT_LT(hit->normal.dot(dir), 0);
  }
  EXPECT_GT(hits, 50);
}

TEST(Scene, ClutterScenesFloatTenToThirtyObjectsOverABackground) {
  int kinds[3] = {0, 0, 0};
  for (uint32_t seed = 0; seed < 30; ++seed) {
    int background = -1;
    const Scene a = MakeClutterScene(seed, &background), b = MakeClutterScene(seed);
    ASSERT_GE(background, 0);
    ASSERT_LE(background, 2);
    ++kinds[background];
    ASSERT_EQ(a.primitives.size(), b.primitives.size());
    EXPECT_EQ(a.primitives.back().center, b.primitives.back().center);
    int floating = 0, rotated = 0;
    for (const auto& prim : a.primitives) {
      const double r = std::hypot(prim.center.x(), prim.center.y());
      if (r < 2.3 && prim.center.z() > 0.1 && prim.type != Primitive::Type::kGround &&
          prim.type != Primitive::Type::kHeightfield && prim.casts_shadow) {
        ++floating;
        rotated += prim.rotated;
      }
    }
    EXPECT_GE(floating, 10);
    EXPECT_LE(floating, 31);
    EXPECT_GT(rotated, 0);
    // The room encloses the cameras' region: a ray from inside hits a wall.
    if (background == 0) {
      EXPECT_FALSE(a.primitives[0].casts_shadow);
      const auto hit = a.Intersect(Eigen::Vector3d(5, 0, 1), Eigen::Vector3d(0, 0, 1));
      ASSERT_TRUE(hit);
    }
  }
  EXPECT_GT(kinds[0], 0);
  EXPECT_GT(kinds[1], 0);
  EXPECT_GT(kinds[2], 0);
}

TEST(Scene, TexturePoolHalvesAreDisjointAndExcludeEvaluationImages) {
  EXPECT_THROW(ParseTextureSplit("test"), std::invalid_argument);
  const auto& manifest = TexturePoolManifest();
  int validation = 0;
  std::set<std::string> names;
  for (const auto& t : manifest) {
    EXPECT_TRUE(names.insert(t.dir + "/" + t.name).second) << t.name;
    EXPECT_EQ(t.name.find("motorcycle"), std::string::npos);
    EXPECT_EQ(t.name.find("aloe"), std::string::npos);
    EXPECT_FALSE(t.licence.empty());
    validation += t.validation;
  }
  EXPECT_GE(validation, static_cast<int>(manifest.size()) / 2 - 2);
  EXPECT_LE(validation, static_cast<int>(manifest.size()) / 2 + 2);
  const auto& train = TexturePool(TextureSplit::kTrain);
  const auto& val = TexturePool(TextureSplit::kValidation);
  if (train.empty() || val.empty()) {
    if (testing::ToolsRequired()) FAIL() << "python3-skimage is required (WTMVS_REQUIRE_TOOLS)";
    GTEST_SKIP() << "no texture package is installed";
  }
  for (const auto& t : train) EXPECT_LE(std::max(t.width, t.height), 384);
  // Loaded once: the same object on the second call.
  EXPECT_EQ(&TexturePool(TextureSplit::kTrain), &train);
}

}  // namespace
}  // namespace wtmvs::synth
