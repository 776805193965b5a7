#include "plugin/commands.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/sparse_model.h"
#include "tests/testing/testing.h"

namespace wtmvs::plugin {
namespace {

std::string SmallWorkspace() {
  const std::string dir = testing::CreateTestDir() + "/ws";
  synth::SynthOptions options;
  options.num_images = 5;
  options.width = 64;
  options.height = 48;
  options.num_points = 500;
  RunSynthImpl(dir, options);
  return dir;
}

TEST(ModelConverterCommand, BinToTxtAndBack) {
  const std::string ws = SmallWorkspace();
  const std::string out = testing::CreateTestDir();
  RunModelConverterImpl(ws + "/sparse", out + "/txt", "TXT");
  RunModelConverterImpl(out + "/txt", out + "/bin", "BIN");
  for (const char* f : {"cameras.bin", "images.bin", "points3D.bin"}) {
    EXPECT_EQ(testing::ReadBytes(ws + "/sparse/" + f), testing::ReadBytes(out + "/bin/" + f)) << f;
  }
  EXPECT_THROW(RunModelConverterImpl(ws + "/sparse", out + "/x", "PLY"), std::invalid_argument);
}

TEST(ViewSelectionCommand, SelectsSourcesForEveryImageAndWritesPairs) {
  ViewSelectionCommandOptions options;
  options.workspace_path = SmallWorkspace();
  options.output_path = options.workspace_path + "/pair.txt";
  const auto views = RunViewSelectionImpl(options);
  ASSERT_EQ(views.size(), 5u);
  for (const auto& v : views) {
    EXPECT_EQ(v.src_ids.size(), 4u);
    // Neighbours on the arc share the most points.
    EXPECT_TRUE(v.src_ids[0] == v.ref_id + 1 || v.src_ids[0] + 1 == v.ref_id);
  }
  EXPECT_EQ(bridge::ReadTextLines(options.output_path)[0], "5");
}

TEST(EvalCommand, GroundTruthMapsScorePerfectlyAndPerturbedOnesDoNot) {
  const std::string dir = testing::CreateTestDir() + "/ws";
  synth::SynthOptions options;
  options.num_images = 3;
  options.width = 64;
  options.height = 48;
  options.num_points = 500;
  options.write_gt_as_stereo = true;
  RunSynthImpl(dir, options);
  const fusion::DepthErrors exact = RunEvalDepthImpl(dir, dir + "/gt/depth_maps", "geometric");
  EXPECT_EQ(exact.coverage, 1.0);
  EXPECT_EQ(exact.within_05, 1.0);
  EXPECT_EQ(exact.abs_rel, 0.0);
  bridge::Mat d = bridge::ReadMat(dir + "/stereo/depth_maps/view_001.png.geometric.bin", bridge::MapKind::kDepth);
  for (float& v : d.data) v *= 1.1f;
  bridge::WriteMat(dir + "/stereo/depth_maps/view_001.png.geometric.bin", d, bridge::MapKind::kDepth);
  const fusion::DepthErrors off = RunEvalDepthImpl(dir, dir + "/gt/depth_maps", "geometric");
  EXPECT_NEAR(off.abs_rel, 0.1 / 3, 0.01);
  EXPECT_LT(off.within_2, 0.8);
  EXPECT_THROW(RunEvalDepthImpl(dir, dir + "/gt/depth_maps", "photometric"), bridge::InputError);
}

TEST(ViewSelectionCommand, BadWorkspacesGiveClearErrors) {
  ViewSelectionCommandOptions options;
  options.workspace_path = SmallWorkspace();
  std::filesystem::remove(options.workspace_path + "/images/view_002.png");
  EXPECT_THROW(RunViewSelectionImpl(options), bridge::InputError);

  options.workspace_path = SmallWorkspace();
  bridge::SparseModel model = bridge::ReadSparseModel(options.workspace_path + "/sparse");
  model.cameras.at(1).model_id = 4;  // OPENCV with distortion
  model.cameras.at(1).params = {64, 64, 32, 24, 0.1, 0, 0, 0};
  bridge::WriteSparseModelBinary(options.workspace_path + "/sparse", model);
  try {
    RunViewSelectionImpl(options);
    FAIL();
  } catch (const bridge::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("image_undistorter"), std::string::npos);
  }

  options.workspace_path = SmallWorkspace();
  model = bridge::ReadSparseModel(options.workspace_path + "/sparse");
  model.points3D.clear();
  for (auto& [id, image] : model.images) image.points2D.clear();
  bridge::WriteSparseModelBinary(options.workspace_path + "/sparse", model);
  try {
    RunViewSelectionImpl(options);
    FAIL();
  } catch (const bridge::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sparse"), std::string::npos);
  }
}

}  // namespace
}  // namespace wtmvs::plugin
