// The built-in fusion on exact GT maps: points on the surface, COLMAP's PLY
// and .vis layout, and (with colmap installed) the same result as
// `colmap stereo_fusion` up to its threading.
#include "fusion/builtin_fusion.h"

#include <algorithm>
#include <cstring>

#include <gtest/gtest.h>

#include "colmap_bridge/ply_io.h"
#include "model/synth/synth_workspace.h"
#include "tests/testing/testing.h"

namespace wtmvs::fusion {
namespace {

synth::SynthResult MakeWorkspace(const std::string& dir) {
  synth::SynthOptions options;
  options.num_images = 5;
  options.width = 96;
  options.height = 72;
  options.num_points = 1000;
  options.write_gt_as_stereo = true;
  return synth::SynthesizeWorkspace(dir, options);
}

// uint64 N, then per point uint32 k and k uint32 indices < num_images.
size_t CheckVisibility(const std::string& path, int num_images) {
  const std::vector<uint8_t> bytes = testing::ReadBytes(path);
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  size_t offset = 8;
  for (uint64_t i = 0; i < n; ++i) {
    uint32_t k = 0;
    std::memcpy(&k, bytes.data() + offset, 4);
    offset += 4;
    EXPECT_GE(k, 1u);
    for (uint32_t j = 0; j < k; ++j, offset += 4) {
      uint32_t index = 0;
      std::memcpy(&index, bytes.data() + offset, 4);
      EXPECT_LT(index, static_cast<uint32_t>(num_images));
    }
  }
  EXPECT_EQ(offset, bytes.size());
  return n;
}

double Quantile(const synth::Scene& scene, const std::vector<bridge::PlyPoint>& points, double q) {
  std::vector<double> d;
  for (const auto& p : points) d.push_back(scene.Distance(p.xyz.cast<double>()));
  std::sort(d.begin(), d.end());
  return d[static_cast<size_t>(q * (d.size() - 1))];
}

TEST(BuiltinFusion, StandardFusionOfGroundTruthLiesOnTheSurface) {
  const std::string dir = testing::CreateTestDir();
  const synth::SynthResult result = MakeWorkspace(dir);
  BuiltinFusionOptions options;
  options.min_num_pixels = 3;
  const BuiltinFusionResult fused = RunBuiltinFusion(dir, dir + "/fused.ply", options);
  const std::vector<bridge::PlyPoint> points = bridge::ReadPly(dir + "/fused.ply");
  ASSERT_EQ(points.size(), fused.num_points);
  ASSERT_GT(points.size(), 500u);
  EXPECT_EQ(CheckVisibility(dir + "/fused.ply.vis", 5), points.size());
  EXPECT_LT(Quantile(result.scene, points, 0.5), 1e-4);
  EXPECT_LT(Quantile(result.scene, points, 0.95), 3e-3);
  for (const auto& p : points) ASSERT_NEAR(p.normal.norm(), 1.f, 1e-4);

  WTMVS_REQUIRE_COLMAP_OR_SKIP();  // the comparison with colmap stereo_fusion
  std::string log;
  ASSERT_EQ(testing::RunCommand(testing::ColmapBinary() + " stereo_fusion --workspace_path " + dir +
                                    " --output_path " + dir + "/colmap.ply --StereoFusion.num_threads 1"
                                    " --StereoFusion.min_num_pixels 3",
                                &log),
            0)
      << log;
  const size_t colmap_points = bridge::ReadPly(dir + "/colmap.ply").size();
  EXPECT_NEAR(static_cast<double>(points.size()), static_cast<double>(colmap_points), 0.03 * colmap_points);
}

TEST(BuiltinFusion, DynamicFusionGivesAPointPerConsistentPixel) {
  const std::string dir = testing::CreateTestDir();
  const synth::SynthResult result = MakeWorkspace(dir);
  BuiltinFusionOptions options;
  options.mode = "dynamic";
  options.min_num_pixels = 3;
  RunBuiltinFusion(dir, dir + "/fused.ply", options);
  const std::vector<bridge::PlyPoint> points = bridge::ReadPly(dir + "/fused.ply");
  size_t gt_pixels = 0;
  for (const auto& view : result.views) {
    for (float d : view.depth.data) gt_pixels += d > 0;
  }
  EXPECT_GT(points.size(), gt_pixels / 2);  // most pixels are seen consistently by >= 2 others
  EXPECT_LE(points.size(), gt_pixels);
  EXPECT_LT(Quantile(result.scene, points, 0.5), 1e-4);
  EXPECT_LT(Quantile(result.scene, points, 0.95), 3e-3);
  EXPECT_EQ(CheckVisibility(dir + "/fused.ply.vis", 5), points.size());
}

TEST(BuiltinFusion, MissingMapsAndBadOptionsAreReported) {
  const std::string dir = testing::CreateTestDir();
  synth::SynthOptions options;
  options.num_images = 3;
  options.width = 48;
  options.height = 32;
  synth::SynthesizeWorkspace(dir, options);  // no maps written
  try {
    RunBuiltinFusion(dir, dir + "/fused.ply", BuiltinFusionOptions());
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("view_000.png.geometric.bin"), std::string::npos) << e.what();
  }
  BuiltinFusionOptions bad;
  bad.mode = "magic";
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::fusion
