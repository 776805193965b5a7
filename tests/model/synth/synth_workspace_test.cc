#include "model/synth/synth_workspace.h"

#include <set>

#include <gtest/gtest.h>

#include "colmap_bridge/image_io.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/ply_io.h"
#include "colmap_bridge/workspace.h"
#include "model/train/mvsnet_io.h"
#include "tests/testing/testing.h"

namespace wtmvs::synth {
namespace {

TEST(SynthWorkspace, WritesAConsistentUndistortedWorkspace) {
  const std::string dir = testing::CreateTestDir();
  SynthOptions options;
  options.num_images = 4;
  options.width = 96;
  options.height = 72;
  options.num_points = 400;
  options.write_gt_as_stereo = true;
  const SynthResult result = SynthesizeWorkspace(dir, options);

  const bridge::Workspace ws(dir);
  const bridge::SparseModel& model = ws.Model();
  ASSERT_EQ(model.images.size(), 4u);
  EXPECT_GT(model.points3D.size(), 100u);
  ws.CheckImagesExist();
  EXPECT_EQ(ws.ReadCheckedFusionConfig().size(), 4u);
  EXPECT_EQ(bridge::ReadPatchMatchConfig(ws.PatchMatchConfigPath()).size(), 4u);

  // Every sparse point lies on the surface and reprojects (SfM +0.5
  // convention) onto its points2D in every track view.
  for (const auto& [id, point] : model.points3D) {
    EXPECT_LT(result.scene.Distance(point.xyz), 1e-6);
    for (const auto& el : point.track) {
      const bridge::Image& image = model.images.at(el.image_id);
      const bridge::MvsCamera camera = bridge::MakeMvsCamera(model.cameras.at(1), image, dir);
      const Eigen::Vector3d p = camera.Project(point.xyz);
      EXPECT_NEAR(p.x() + 0.5, image.points2D[el.point2D_idx].x, 1e-6);
      EXPECT_NEAR(p.y() + 0.5, image.points2D[el.point2D_idx].y, 1e-6);
    }
  }
  // GT depth back-projects onto the surface.
  const std::string name = result.names[1];
  const bridge::Mat depth = bridge::ReadMat(dir + "/gt/depth_maps/" + name + ".bin", bridge::MapKind::kDepth);
  const bridge::MvsCamera camera =
      bridge::MakeMvsCamera(model.cameras.at(1), model.images.at(2), dir);
  int valid = 0;
  for (int r = 0; r < depth.height; r += 3) {
    for (int c = 0; c < depth.width; c += 3) {
      if (depth.At(r, c) <= 0) continue;
      ++valid;
      EXPECT_LT(result.scene.Distance(camera.Unproject(c, r, depth.At(r, c))), 1e-5);
    }
  }
  EXPECT_GT(valid, 300);  // of 768 samples; the rest is sky
  EXPECT_NO_THROW(bridge::ReadDepthAndNormal(ws.DepthMapPath(name, bridge::InputType::kGeometric),
                                             ws.NormalMapPath(name, bridge::InputType::kGeometric)));
  EXPECT_EQ(bridge::ReadRgbImage(ws.ImagePath(name)).width, 96);
}

TEST(SynthWorkspace, BlendedMvsLayoutMatchesTheGroundTruth) {
  const std::string root = testing::CreateTestDir();
  SynthOptions options;
  options.num_images = 5;
  options.width = 64;
  options.height = 48;
  options.num_points = 600;
  const SynthResult result = SynthesizeScene(options);
  WriteBlendedMvsScene(root, "scene", result, 3);
  const auto pairs = train::ReadPairFile(root + "/scene/cams/pair.txt");
  ASSERT_EQ(pairs.size(), 5u);
  EXPECT_EQ(pairs[2].srcs.size(), 3u);
  const bridge::Mat depth = train::ReadPfm(root + "/scene/rendered_depth_maps/00000002.pfm");
  EXPECT_EQ(depth.data, result.views[2].depth.data);
  const train::MvsnetCamera cam = train::ReadMvsnetCamera(root + "/scene/cams/00000002_cam.txt");
  EXPECT_TRUE(cam.intrinsic.isApprox(result.cameras[2].K, 1e-8));
  const Eigen::Vector3d t = cam.extrinsic.topRightCorner<3, 1>();
  EXPECT_TRUE(t.isApprox(result.cameras[2].t, 1e-8));
  // The sparse depth range (x0.75 / x1.25) covers the GT depth of the view.
  float lo = 1e9f, hi = 0;
  for (float d : depth.data) {
    if (d > 0) lo = std::min(lo, d), hi = std::max(hi, d);
  }
  EXPECT_LT(cam.depth_min, lo);
  EXPECT_GT(cam.depth_max, hi);
  EXPECT_EQ(bridge::ReadRgbImage(root + "/scene/blended_images/00000002.png").width, 64);
}

TEST(SynthWorkspace, GtPointCloudLiesOnTheSurface) {
  const std::string dir = testing::CreateTestDir();
  SynthOptions options;
  options.num_images = 2;
  options.width = 48;
  options.height = 32;
  options.num_points = 0;
  const SynthResult result = SynthesizeScene(options);
  WriteGtPointCloud(dir + "/gt.ply", result, 1);
  const auto points = bridge::ReadPly(dir + "/gt.ply");
  EXPECT_GT(points.size(), 1000u);
  for (size_t i = 0; i < points.size(); i += 7) {
    ASSERT_LT(result.scene.Distance(points[i].xyz.cast<double>()), 1e-5);
    EXPECT_NEAR(points[i].normal.norm(), 1.f, 1e-4);
  }
}

TEST(SynthWorkspace, DeterministicFromSeed) {
  SynthOptions options;
  options.num_images = 3;
  options.width = 48;
  options.height = 32;
  options.num_points = 100;
  const std::string a = testing::CreateTestDir(), b = testing::CreateTestDir();
  SynthesizeWorkspace(a, options);
  SynthesizeWorkspace(b, options);
  EXPECT_EQ(testing::ReadBytes(a + "/sparse/points3D.bin"), testing::ReadBytes(b + "/sparse/points3D.bin"));
  EXPECT_EQ(testing::ReadBytes(a + "/images/view_001.png"), testing::ReadBytes(b + "/images/view_001.png"));
}

TEST(SynthWorkspace, WalkScenesHaveLargeDepthRangesAndExactTracks) {
  SynthOptions options;
  options.scene_type = "walk";
  options.appearance = "rich";
  options.num_images = 5;
  options.width = 80;
  options.height = 64;
  options.num_points = 300;
  const SynthResult result = SynthesizeScene(options);
  float dmin = 1e9, dmax = 0;
  for (const auto& view : result.views) {
    for (float d : view.depth.data) {
      if (d > 0) dmin = std::min(dmin, d), dmax = std::max(dmax, d);
    }
  }
  EXPECT_GT(dmax / dmin, 4.f);  // street-level: near terrain and far buildings
  ASSERT_GT(result.model.points3D.size(), 50u);
  for (const auto& [id, point] : result.model.points3D) {
    for (const auto& el : point.track) {
      const bridge::Image& image = result.model.images.at(el.image_id);
      const Eigen::Vector3d p = result.cameras[el.image_id - 1].Project(point.xyz);
      EXPECT_NEAR(image.points2D[el.point2D_idx].x, p.x() + 0.5, 1e-9);
    }
  }
}

TEST(SynthWorkspace, OptionsAreChecked) {
  SynthOptions options;
  options.num_images = 1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = SynthOptions();
  options.scene_type = "city";
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = SynthOptions();
  options.appearance = "fancy";
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = SynthOptions();
  options.texture_path = "/nonexistent";
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = SynthOptions();
  options.low_texture_share = 1.5;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

TEST(SynthWorkspace, LowTextureShareReachesTheScene) {
  SynthOptions options;
  options.scene_type = "clutter";
  options.appearance = "photo";
  options.num_images = 2;
  options.width = 32;
  options.height = 32;
  options.num_points = 0;
  const auto flat_surfaces = [](const SynthResult& result) {
    int flat = 0;
    for (const auto& prim : result.scene.primitives) flat += prim.material.contrast < 0.1;
    return flat;
  };
  const SynthResult own = SynthesizeScene(options);
  options.low_texture_share = 1.0;  // every surface but the first
  const SynthResult all = SynthesizeScene(options);
  ASSERT_EQ(all.scene.primitives.size(), own.scene.primitives.size());
  EXPECT_LT(flat_surfaces(own), static_cast<int>(own.scene.primitives.size()) / 2);
  EXPECT_EQ(flat_surfaces(all), static_cast<int>(all.scene.primitives.size()) - 1);
}

TEST(SynthWorkspace, RecipeV1ScenesAreExactDeterministicAndVaried) {
  SynthOptions options;
  options.scene_type = "clutter";
  options.appearance = "photo";
  options.num_images = 5;
  options.width = 80;
  options.height = 64;
  options.num_points = 300;
  options.seed = 21;
  const SynthResult a = SynthesizeScene(options), b = SynthesizeScene(options);
  EXPECT_EQ(a.views[2].image.data, b.views[2].image.data);
  EXPECT_EQ(a.rig, b.rig);
  EXPECT_GT(a.model.points3D.size(), 30u);
  int valid = 0;
  for (size_t v = 0; v < a.views.size(); ++v) {
    const bridge::Mat& depth = a.views[v].depth;
    for (int r = 0; r < depth.height; r += 4) {
      for (int c = 0; c < depth.width; c += 4) {
        if (depth.At(r, c) <= 0) continue;
        ++valid;
        ASSERT_LT(a.scene.Distance(a.cameras[v].Unproject(c, r, depth.At(r, c))), 1e-5);
      }
    }
  }
  EXPECT_GT(valid, 500);
  // Rigs vary with the seed: orbits, walks; spacing and focal length.
  std::set<std::string> rigs;
  std::set<double> focals;
  for (uint32_t seed = 0; seed < 12; ++seed) {
    options.seed = seed;
    const Scene scene = MakeClutterScene(seed);
    std::string rig;
    const auto cameras = MakeRandomRigCameras(options, scene, &rig);
    ASSERT_EQ(cameras.size(), 5u);
    rigs.insert(rig.substr(0, rig.find(' ')));
    focals.insert(cameras[0].K(0, 0));
    for (const auto& camera : cameras) {
      // The cluster centre is in front of every camera and near the image.
      const Eigen::Vector3d p = camera.Project(Eigen::Vector3d(0, 0, 1.2));
      EXPECT_GT(p.z(), 2.0);
      EXPECT_GT(p.x(), -0.5 * options.width);
      EXPECT_LT(p.x(), 1.5 * options.width);
    }
  }
  EXPECT_GE(rigs.size(), 2u);
  EXPECT_GE(focals.size(), 10u);
}

}  // namespace
}  // namespace wtmvs::synth
