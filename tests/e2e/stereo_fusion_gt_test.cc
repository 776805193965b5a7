// Maps written by our writer are fused by the real `colmap stereo_fusion`:
// exact GT depth with GT normals, and with normals estimated from depth.
#include <algorithm>
#include <filesystem>

#include <gtest/gtest.h>

#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/ply_io.h"
#include "colmap_bridge/workspace.h"
#include "fusion/normals.h"
#include "model/synth/synth_workspace.h"
#include "tests/testing/testing.h"

namespace wtmvs {
namespace {

synth::SynthResult MakeWorkspace(const std::string& dir) {
  synth::SynthOptions options;
  options.num_images = 6;
  options.width = 128;
  options.height = 96;
  options.num_points = 1500;
  options.write_gt_as_stereo = true;
  return synth::SynthesizeWorkspace(dir, options);
}

std::vector<Eigen::Vector3d> Fuse(const std::string& ws) {
  std::string log;
  const int rc = testing::RunCommand(
      testing::ColmapBinary() + " stereo_fusion --workspace_path " + ws +
          " --output_path " + ws + "/fused.ply --StereoFusion.num_threads 1"
          " --StereoFusion.min_num_pixels 3",
      &log);
  EXPECT_EQ(rc, 0) << log;
  std::vector<Eigen::Vector3d> points;
  for (const auto& p : bridge::ReadPly(ws + "/fused.ply")) points.push_back(p.xyz.cast<double>());
  return points;
}

// Fused points are medians over several views' pixels, so at depth edges and
// on curved surfaces a few sit off the surface; the bulk must be on it. The
// pixel footprint at the scene's ~4.5 units depth is ~0.035 (128 px wide).
void ExpectOnSurface(const synth::Scene& scene, const std::vector<Eigen::Vector3d>& points,
                     size_t min_points) {
  ASSERT_GE(points.size(), min_points);
  std::vector<double> d;
  for (const auto& p : points) d.push_back(scene.Distance(p));
  std::sort(d.begin(), d.end());
  EXPECT_LT(d[d.size() / 2], 1e-4);               // median: on the surface
  EXPECT_LT(d[static_cast<size_t>(0.95 * d.size())], 2e-3);
  EXPECT_LT(d[static_cast<size_t>(0.99 * d.size())], 1e-2);
}

TEST(StereoFusionGt, GroundTruthMapsFuseOntoTheSurface) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  const synth::SynthResult result = MakeWorkspace(dir);
  ExpectOnSurface(result.scene, Fuse(dir), 2000);
}

TEST(StereoFusionGt, NormalsFromDepthWorkWithColmapFusion) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  const synth::SynthResult result = MakeWorkspace(dir);
  const bridge::Workspace ws(dir);
  for (size_t i = 0; i < result.names.size(); ++i) {
    const std::string& name = result.names[i];
    const bridge::Mat depth = bridge::ReadMat(ws.DepthMapPath(name, bridge::InputType::kGeometric),
                                              bridge::MapKind::kDepth);
    bridge::WriteMat(ws.NormalMapPath(name, bridge::InputType::kGeometric),
                     fusion::NormalsFromDepth(depth, result.cameras[i]), bridge::MapKind::kNormal);
  }
  ExpectOnSurface(result.scene, Fuse(dir), 2000);
}

TEST(StereoFusionGt, HalfResolutionMapsUseScaledIntrinsics) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  const synth::SynthResult result = MakeWorkspace(dir);
  const bridge::Workspace ws(dir);
  // Re-render at 64x48 with K scaled per axis, the size the network writes.
  for (size_t i = 0; i < result.names.size(); ++i) {
    const bridge::MvsCamera small = result.cameras[i].Rescaled(64, 48);
    bridge::Mat depth(64, 48, 1, 0.f);
    for (int r = 0; r < 48; ++r) {
      for (int c = 0; c < 64; ++c) {
        const Eigen::Vector3d origin = small.Center();
        const Eigen::Vector3d dir3 = (small.R.transpose() * (small.K.inverse() * Eigen::Vector3d(c, r, 1))).normalized();
        if (const auto hit = result.scene.Intersect(origin, dir3)) {
          depth.At(r, c) = static_cast<float>((small.R * hit->point + small.t).z());
        }
      }
    }
    bridge::WriteMat(ws.DepthMapPath(result.names[i], bridge::InputType::kGeometric), depth, bridge::MapKind::kDepth);
    bridge::WriteMat(ws.NormalMapPath(result.names[i], bridge::InputType::kGeometric),
                     fusion::NormalsFromDepth(depth, small), bridge::MapKind::kNormal);
  }
  ExpectOnSurface(result.scene, Fuse(dir), 500);
}

}  // namespace
}  // namespace wtmvs
