#include "plugin/commands.h"

#include <algorithm>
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

TEST(SynthCommand, TextureListNamesEachHalfOfThePoolOnceAndNoEvaluationImage) {
  const std::string dir = testing::CreateTestDir();
  std::vector<std::string> train, val;
  for (const auto& [split, lines] : {std::pair{"train", &train}, std::pair{"val", &val}}) {
    const std::string path = RunSynthTextureListImpl(dir + "/" + split, split);
    for (const std::string& line : bridge::ReadTextLines(path)) {
      if (line.empty() || line[0] == '#') continue;
      const std::vector<std::string> fields = bridge::Split(line, '\t');
      ASSERT_EQ(fields.size(), 5u) << line;
      EXPECT_EQ(fields[3], split) << line;
      EXPECT_EQ(fields[4], bridge::FileExists(fields[0]) ? "1" : "0") << line;
      EXPECT_EQ(fields[0].find("motorcycle"), std::string::npos);
      lines->push_back(fields[0]);
    }
  }
  EXPECT_GT(train.size(), 10u);
  EXPECT_GT(val.size(), 10u);
  for (const std::string& t : train) EXPECT_EQ(std::count(val.begin(), val.end(), t), 0) << t;
  // "" is the training half, as for rendering; other names are refused.
  EXPECT_EQ(bridge::ReadTextLines(RunSynthTextureListImpl(dir + "/default", "")).size(), train.size() + 1);
  EXPECT_THROW(RunSynthTextureListImpl(dir + "/bad", "test"), std::invalid_argument);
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

// 3 views with the GT maps written as the geometric maps.
std::string GtMapsWorkspace() {
  const std::string dir = testing::CreateTestDir() + "/ws";
  synth::SynthOptions options;
  options.num_images = 3;
  options.width = 64;
  options.height = 48;
  options.num_points = 500;
  options.write_gt_as_stereo = true;
  RunSynthImpl(dir, options);
  return dir;
}

TEST(EvalCommand, GroundTruthMapsScorePerfectlyAndPerturbedOnesDoNot) {
  const std::string dir = GtMapsWorkspace();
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

TEST(EvalCommand, ABadBoundingBoxFileIsNamedWithLineAndValue) {
  const std::string dir = GtMapsWorkspace();
  PointEvalCommandOptions options;
  options.workspace_path = dir;
  options.input_path = options.gt_path = dir + "/gt/points.ply";
  options.bbox_path = dir + "/bbox.txt";
  auto write = [&](const std::string& text) { testing::WriteBytes(options.bbox_path, {text.begin(), text.end()}); };
  write("-1 -1 -1\n1 1 1.5x\n");
  try {
    RunEvalPointsImpl(options);
    ADD_FAILURE() << "no error for a malformed bounding box";
  } catch (const bridge::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(options.bbox_path), std::string::npos) << what;
    EXPECT_NE(what.find("line 2"), std::string::npos) << what;
    EXPECT_NE(what.find("'1.5x'"), std::string::npos) << what;
  }
  write("-1 -1 -1 1 1\n");
  EXPECT_THROW(RunEvalPointsImpl(options), bridge::InputError);
  write("1 -1 -1 -1 1 1\n");  // min_x > max_x: an empty box would score nothing
  EXPECT_THROW(RunEvalPointsImpl(options), bridge::InputError);
  write("-10 -10 -10\n10 10 10\n");
  EXPECT_GT(RunEvalPointsImpl(options).fscore, 0.99);
}

TEST(CompareCommand, AWorkspaceAgreesWithItselfAndNotWithAScaledCopy) {
  const std::string a = GtMapsWorkspace();
  const std::string b = testing::CreateTestDir() + "/b";
  std::filesystem::copy(a, b, std::filesystem::copy_options::recursive);
  for (const auto& row : RunCompareImpl(a, a, "geometric", a + "/gt/depth_maps")) {
    EXPECT_EQ(row.agreement, 1.0) << row.name;
    EXPECT_EQ(row.median_rel_diff, 0.0) << row.name;
    EXPECT_EQ(row.coverage, row.other_coverage) << row.name;
    EXPECT_EQ(row.ours.within_05, 1.0) << row.name;
  }
  // B's view_001 map 2 % deeper: it disagrees everywhere, and only B's score drops.
  const std::string path = b + "/stereo/depth_maps/view_001.png.geometric.bin";
  bridge::Mat d = bridge::ReadMat(path, bridge::MapKind::kDepth);
  for (float& v : d.data) v *= 1.02f;
  bridge::WriteMat(path, d, bridge::MapKind::kDepth);
  const std::vector<CompareRow> rows = RunCompareImpl(a, b, "geometric", a + "/gt/depth_maps");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1].agreement, 0.0);
  EXPECT_NEAR(rows[1].median_rel_diff, 0.02 / 1.02, 1e-4);
  EXPECT_EQ(rows[1].ours.within_1, 1.0);
  EXPECT_LT(rows[1].other.within_1, rows[1].ours.within_1);
  EXPECT_EQ(rows[0].agreement, 1.0);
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
