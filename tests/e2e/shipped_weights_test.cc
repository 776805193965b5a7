// The shipped default weights on held-out synthesized scenes (seeds never
// used in training, docs/model-card.md): depth maps well within the range
// an untrained network cannot reach, depth that holds up on a 360-degree
// ring textured with the texture pool's held-out half, and fused point
// clouds (COLMAP's stereo_fusion and the built-in fusion) on the GT surface.
#include <gtest/gtest.h>

#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/ply_io.h"
#include "colmap_bridge/view_selection.h"
#include "colmap_bridge/workspace.h"
#include "fusion/depth_evaluation.h"
#include "fusion/point_cloud_evaluation.h"
#include "model/checkpoint.h"
#include "model/default_weights.h"
#include "model/dense_controller.h"
#include "model/synth/synth_workspace.h"
#include "model/synth/texture_pool.h"
#include "model/wtmvsnet.h"
#include "tests/testing/testing.h"

namespace wtmvs {
namespace {

using bridge::InputType;

// Held-out scene 5001: 6 views of 160x128 (the model card's scenes are 320x256).
std::string MakeScene(const std::string& dir) {
  synth::SynthOptions options;
  options.seed = 5001;
  options.num_images = 6;
  options.width = 160;
  options.height = 128;
  options.arc_deg = 60;
  synth::SynthesizeWorkspace(dir, options);
  return dir;
}

model::DenseOptions Options(const std::string& ws, const std::string& checkpoint) {
  model::DenseOptions options;
  options.workspace_path = ws;
  options.checkpoint = checkpoint;  // "": the shipped weights
  options.fusion = "none";
  options.num_threads = 2;
  options.refine.num_iterations = 0;  // the weights alone; the ring test also runs the default refinement
  options.refine.geometric_iterations = 0;
  return options;
}

fusion::DepthErrors Score(const std::string& ws, InputType type) {
  const bridge::Workspace w(ws);
  const auto ranges = bridge::ComputeDepthRanges(w.Model(), bridge::DepthRangeOptions(), w.SparseDir());
  std::vector<fusion::DepthErrors> all;
  for (const auto& [id, image] : w.Model().images) {
    all.push_back(fusion::CompareDepth(bridge::ReadMat(w.DepthMapPath(image.name, type), bridge::MapKind::kDepth),
                                       bridge::ReadMat(ws + "/gt/depth_maps/" + image.name + ".bin",
                                                       bridge::MapKind::kDepth),
                                       ranges.at(id).min, ranges.at(id).max));
  }
  return fusion::MeanErrors(all);
}

TEST(ShippedWeights, BeatAnUntrainedNetworkOnAHeldOutScene) {
  const std::string dir = testing::CreateTestDir();
  const std::string trained_ws = MakeScene(dir + "/trained");
  model::DenseOptions options = Options(trained_ws, "");
  options.min_confidence = 0;  // score every pixel
  model::RunDense(options);
  const fusion::DepthErrors trained = Score(trained_ws, InputType::kPhotometric);

  // The same architecture with random weights.
  const model::CheckpointInfo info = model::ReadCheckpointInfo(model::DefaultCheckpointPath());
  torch::manual_seed(0);
  model::WtMvsNet net(info.options);
  model::SaveCheckpoint(dir + "/untrained.ckpt", *net, info.options);
  const std::string untrained_ws = MakeScene(dir + "/untrained");
  options = Options(untrained_ws, dir + "/untrained.ckpt");
  options.min_confidence = 0;
  model::RunDense(options);
  const fusion::DepthErrors untrained = Score(untrained_ws, InputType::kPhotometric);

  std::printf("shipped: %.1f%% within 1%% of the range, mae/range %.4f; untrained: %.1f%%, %.4f\n",
              100 * trained.within_1, trained.mae_over_range, 100 * untrained.within_1, untrained.mae_over_range);
  // At 160x128 the shipped model reaches ~86 % (v4 measured 86.0 %; v3 85.2 % with the local read-out,
  // 85.0 % with winner-take-all; v2 84.7 %; v0: ~75 %);
  // random weights ~3 %.
  EXPECT_GT(trained.within_1, 0.6);
  EXPECT_LT(trained.mae_over_range, 0.03);
  EXPECT_LT(untrained.within_1, 0.3);
  EXPECT_GT(untrained.mae_over_range, 0.08);
}

// Out of the training distribution of recipe v0 (the issue that recipe v1
// answers): 20 views on a full ring (18 degrees apart), photographs of the
// texture pool's validation half. docs/model-card.md gives the measured
// figures; the floors sit a few points under them.
TEST(ShippedWeights, HoldUpOnAHeldOutRingWithHeldOutTextures) {
  if (synth::TexturePool(synth::TextureSplit::kValidation).empty()) {
    if (testing::ToolsRequired()) FAIL() << "the texture pool's packages are required (WTMVS_REQUIRE_TOOLS)";
    GTEST_SKIP() << "no texture package is installed";
  }
  const std::string ws = testing::CreateTestDir() + "/ring";
  synth::SynthOptions synth;
  synth.seed = 5200;
  synth.num_images = 20;
  synth.width = 160;
  synth.height = 128;
  synth.arc_deg = 360;
  synth.appearance = "rich";
  synth.texture_split = "val";
  synth::SynthesizeWorkspace(ws, synth);
  model::DenseOptions options = Options(ws, "");
  options.min_confidence = 0;  // score every pixel
  model::RunDense(options);
  const fusion::DepthErrors photometric = Score(ws, InputType::kPhotometric);
  const fusion::DepthErrors geometric = Score(ws, InputType::kGeometric);
  std::printf("held-out ring, network: photometric %.1f%% within 1%% of the range; geometric coverage %.1f%%, "
              "%.1f%% within 1%%\n", 100 * photometric.within_1, 100 * geometric.coverage, 100 * geometric.within_1);
  // Measured with v7 and the local read-out (v6; v5; v4; v3 local / v3 winner-take-all; v2, v1 winner-take-all):
  EXPECT_GT(photometric.within_1, 0.74);  // 0.833 (0.828; 0.832; 0.825; 0.819 / 0.818; 0.803, 0.780)
  EXPECT_GT(geometric.coverage, 0.65);    // 0.773 (0.767; 0.769; 0.759; 0.758 / 0.750; 0.732, 0.698)
  EXPECT_GT(geometric.within_1, 0.9);      // 0.958 (0.956; 0.952; 0.954; 0.950 / 0.950; 0.947, 0.932)

  // dense's defaults: the network's maps refined against the sources, then for consistency (model/refine/).
  options.refine = model::RefineOptions();
  options.overwrite = true;
  model::RunDense(options);
  const fusion::DepthErrors refined = Score(ws, InputType::kPhotometric);
  const fusion::DepthErrors refined_geometric = Score(ws, InputType::kGeometric);
  std::printf("held-out ring, refined: photometric %.1f%% within 1%% of the range; geometric coverage %.1f%%, "
              "%.1f%% within 1%%\n", 100 * refined.within_1, 100 * refined_geometric.coverage,
              100 * refined_geometric.within_1);
  // Measured with v4, 4 sweeps and the geometric pass's 2: 0.910, 0.935, 0.960 (without the pass 0.910,
  // 0.886, 0.970); with v5 the same to the digit; with v6 0.911, 0.934, 0.960; with v7 the same to the digit.
  EXPECT_GT(refined.within_1, 0.87);
  EXPECT_GT(refined_geometric.coverage, 0.89);
  EXPECT_GT(refined_geometric.within_1, 0.93);
  EXPECT_GT(refined.within_1, photometric.within_1);
  EXPECT_GT(refined_geometric.coverage, geometric.coverage);
}

TEST(ShippedWeights, FusedCloudsLieOnTheGroundTruthSurface) {
  const std::string ws = MakeScene(testing::CreateTestDir() + "/ws");
  model::DenseOptions options = Options(ws, "");
  options.fusion = "builtin";
  options.builtin_fusion.mode = "dynamic";
  model::RunDense(options);
  const double scene_depth = bridge::MedianSceneDepth(bridge::Workspace(ws).Model());
  fusion::PointCloudEvalOptions eval;
  eval.tau = 0.01 * scene_depth;
  eval.outlier_cap = 10 * eval.tau;
  std::vector<Eigen::Vector3f> gt;
  for (const auto& p : bridge::ReadPly(ws + "/gt/points.ply")) gt.push_back(p.xyz);
  auto score = [&](const std::string& ply) {
    std::vector<Eigen::Vector3f> points;
    for (const auto& p : bridge::ReadPly(ply)) points.push_back(p.xyz);
    return fusion::EvaluatePointCloud(points, gt, eval);
  };
  const fusion::PointCloudScores builtin = score(ws + "/fused.ply");
  std::printf("built-in dynamic fusion: %zu points, precision %.1f%%, recall %.1f%%, F %.1f%%\n", builtin.num_points,
              100 * builtin.precision, 100 * builtin.recall, 100 * builtin.fscore);
  EXPECT_GT(builtin.precision, 0.9);
  EXPECT_GT(builtin.fscore, 0.6);

  if (!testing::ToolsRequired() && testing::ColmapBinary().empty()) GTEST_SKIP() << "colmap is not installed";
  options.fusion = "colmap";
  options.stereo_fusion.stereo_fusion_options = {{"num_threads", "1"}};
  model::RunDense(options);  // maps exist: only fusion runs
  const fusion::PointCloudScores colmap = score(ws + "/fused.ply");
  std::printf("colmap stereo_fusion: %zu points, precision %.1f%%, recall %.1f%%, F %.1f%%\n", colmap.num_points,
              100 * colmap.precision, 100 * colmap.recall, 100 * colmap.fscore);
  EXPECT_GT(colmap.precision, 0.9);
  EXPECT_GT(colmap.num_points, 100u);  // COLMAP merges ~5 px per view into a point: sparse at 160x128
}

}  // namespace
}  // namespace wtmvs
