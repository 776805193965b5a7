#include "model/train/dataset.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "colmap_bridge/image_io.h"
#include "model/train/mvsnet_io.h"
#include "tests/model/model_testing.h"
#include "tests/testing/testing.h"

namespace wtmvs::train {
namespace {

TEST(BlendedMvsDataset, LoadsCropsAndShiftsThePrincipalPoint) {
  const std::string root = testing::CreateTestDir();
  testing::WriteBlendedMvsScene(root, "sceneA", 4, 48, 64, 1);
  testing::WriteBlendedMvsScene(root, "sceneB", 4, 48, 64, 2);
  DatasetOptions options;
  options.num_views = 3;
  options.height = 32;
  options.width = 48;
  const auto dataset = OpenDataset("blendedmvs", root, options);
  ASSERT_EQ(dataset->size(), 8u);
  std::mt19937 rng(0);
  const MvsSample s = dataset->Get(1, &rng);
  EXPECT_EQ(s.images.sizes(), torch::IntArrayRef({3, 3, 32, 48}));
  EXPECT_EQ(s.depth.sizes(), torch::IntArrayRef({3, 32, 48}));
  EXPECT_EQ(s.id, "sceneA/1");
  EXPECT_GT(s.depth_max, s.depth_min);
  // The crop offset is subtracted from cx, cy: the full-size cx is 32.
  const float cx = s.K[0][0][2].item<float>();
  EXPECT_LE(cx, 32.f);
  EXPECT_GE(cx, 32.f - 16);
  // Depth and image crops agree: a pixel's GT depth equals the full map at the shifted position.
  const bridge::Mat full = ReadPfm(root + "/sceneA/rendered_depth_maps/00000001.pfm");
  const int x0 = static_cast<int>(32 - cx), y0 = static_cast<int>(24 - s.K[0][1][2].item<float>());
  EXPECT_FLOAT_EQ(s.depth[0][5][7].item<float>(), full.At(y0 + 5, x0 + 7));
}

// Index of the scene view whose extrinsic equals `E` (-1 if none).
int ViewWithExtrinsic(const std::string& scene_dir, int num_views, const torch::Tensor& E) {
  for (int v = 0; v < num_views; ++v) {
    char name[32];
    std::snprintf(name, sizeof(name), "/cams/%08d_cam.txt", v);
    const Eigen::Matrix4f e = ReadMvsnetCamera(scene_dir + name).extrinsic.cast<float>();
    const torch::Tensor t = torch::from_blob(Eigen::Matrix4f(e.transpose()).data(), {4, 4}).clone();
    if (torch::allclose(t, E, 1e-5, 1e-6)) return v;
  }
  return -1;
}

TEST(BlendedMvsDataset, SourcePoolDrawsSourcesBeyondTheBestOnes) {
  const std::string root = testing::CreateTestDir();
  testing::WriteBlendedMvsScene(root, "sceneA", 5, 32, 32, 1);
  const auto pairs = ReadPairFile(root + "/sceneA/cams/pair.txt");
  ASSERT_GE(pairs[0].srcs.size(), 4u);
  DatasetOptions options;
  options.num_views = 3;
  options.height = options.width = 32;
  std::set<int> seen;
  std::mt19937 rng(3);
  for (const int pool : {0, 4}) {
    options.source_pool = pool;
    const auto dataset = OpenDataset("blendedmvs", root, options);
    seen.clear();
    for (int draw = 0; draw < 24; ++draw) {
      const MvsSample s = dataset->Get(0, &rng);
      ASSERT_EQ(ViewWithExtrinsic(root + "/sceneA", 5, s.E[0]), pairs[0].ref);
      const int a = ViewWithExtrinsic(root + "/sceneA", 5, s.E[1]);
      const int b = ViewWithExtrinsic(root + "/sceneA", 5, s.E[2]);
      ASSERT_NE(a, b);
      // Sources keep pair.txt's order.
      const auto rank = [&](int v) { return std::find(pairs[0].srcs.begin(), pairs[0].srcs.end(), v) - pairs[0].srcs.begin(); };
      ASSERT_LT(rank(a), rank(b));
      seen.insert(a);
      seen.insert(b);
    }
    if (pool == 0) {
      EXPECT_EQ(seen, std::set<int>({pairs[0].srcs[0], pairs[0].srcs[1]}));
    } else {
      EXPECT_EQ(seen, std::set<int>(pairs[0].srcs.begin(), pairs[0].srcs.begin() + 4));
    }
  }
  options.source_pool = -1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

TEST(BlendedMvsDataset, MinNumViewsMixesViewCounts) {
  const std::string root = testing::CreateTestDir();
  testing::WriteBlendedMvsScene(root, "sceneA", 5, 32, 32, 2);
  DatasetOptions options;
  options.num_views = 4;
  options.min_num_views = 2;
  options.height = options.width = 32;
  const auto dataset = OpenDataset("blendedmvs", root, options);
  std::mt19937 rng(5);
  std::set<int64_t> counts;
  for (int draw = 0; draw < 30; ++draw) {
    const MvsSample s = dataset->Get(0, &rng);
    EXPECT_EQ(s.images.size(0), s.K.size(0));
    EXPECT_EQ(s.images.size(0), s.depth.size(0));
    counts.insert(s.images.size(0));
  }
  EXPECT_EQ(counts, std::set<int64_t>({2, 3, 4}));
  options.min_num_views = 0;  // off: always num_views
  const auto fixed = OpenDataset("blendedmvs", root, options);
  EXPECT_EQ(fixed->Get(0, &rng).images.size(0), 4);
  options.min_num_views = 5;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options.min_num_views = 1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

TEST(DtuDataset, ReadsTheMvsnetTrainingLayout) {
  const std::string root = testing::CreateTestDir();
  // Build a 2-scan DTU layout from a BlendedMVS-style render: K at 1/4 scale,
  // 1/4-resolution depth in Depths/.
  testing::WriteBlendedMvsScene(root + "/src", "s", 3, 32, 48, 3);
  std::filesystem::create_directories(root + "/Cameras/train");
  std::filesystem::copy_file(root + "/src/s/cams/pair.txt", root + "/Cameras/pair.txt");
  for (int v = 0; v < 3; ++v) {
    char id8[16], id4[16], id3[16];
    std::snprintf(id8, sizeof(id8), "%08d", v);
    std::snprintf(id4, sizeof(id4), "%04d", v);
    std::snprintf(id3, sizeof(id3), "%03d", v + 1);
    MvsnetCamera cam = ReadMvsnetCamera(root + "/src/s/cams/" + id8 + "_cam.txt");
    cam.intrinsic.topRows(2) /= 4;
    WriteMvsnetCamera(root + "/Cameras/train/" + std::string(id8) + "_cam.txt", cam);
    const bridge::Mat depth = ReadPfm(root + "/src/s/rendered_depth_maps/" + id8 + ".pfm");
    bridge::Mat quarter(12, 8, 1);
    for (int r = 0; r < 8; ++r)
      for (int c = 0; c < 12; ++c) quarter.At(r, c) = depth.At(4 * r, 4 * c);
    for (const char* scan : {"scan1", "scan4"}) {
      WritePfm(root + "/Depths/" + scan + "_train/depth_map_" + id4 + ".pfm", quarter);
      for (int light = 0; light < 7; ++light) {
        std::filesystem::create_directories(root + "/Rectified/" + scan + "_train");
        std::filesystem::copy_file(root + "/src/s/blended_images/" + id8 + ".png",
                                   root + "/Rectified/" + scan + "_train/rect_" + id3 + "_" + std::to_string(light) +
                                       "_r5000.png");
      }
    }
  }
  DatasetOptions options;
  options.num_views = 3;
  options.height = 0;
  options.width = 0;
  options.lighting = 3;
  const auto dataset = OpenDataset("dtu", root, options);
  ASSERT_EQ(dataset->size(), 6u);
  std::mt19937 rng(0);
  const MvsSample s = dataset->Get(4, &rng);
  EXPECT_EQ(s.id, "scan4/1");
  EXPECT_EQ(s.depth.sizes(), torch::IntArrayRef({3, 32, 48}));
  const MvsnetCamera full = ReadMvsnetCamera(root + "/src/s/cams/00000001_cam.txt");
  EXPECT_NEAR(s.K[0][0][0].item<float>(), full.intrinsic(0, 0), 1e-3);  // x4 back to full size
  EXPECT_THROW(OpenDataset("dtu", root + "/missing", options), std::exception);
  EXPECT_THROW(OpenDataset("eth3d", root, options), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::train
