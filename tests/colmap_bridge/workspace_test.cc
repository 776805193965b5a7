#include "colmap_bridge/workspace.h"

#include <fstream>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

using Sources = PatchMatchProblemSpec::Sources;

TEST(PatchMatchConfig, ParsesEveryForm) {
  const std::vector<std::string> lines = {
      "# comment", "", "  a.png  ", "__all__", "b.png", "__auto__, 7", "# between",
      "sub/c.png", "a.png,  b.png ,d.png", "d.png", "  __auto__,3  "};
  const auto problems = ParsePatchMatchConfig(lines, "cfg");
  ASSERT_EQ(problems.size(), 4u);
  EXPECT_EQ(problems[0].ref_name, "a.png");
  EXPECT_EQ(problems[0].sources, Sources::kAll);
  EXPECT_EQ(problems[1].sources, Sources::kAuto);
  EXPECT_EQ(problems[1].num_auto, 7);
  EXPECT_EQ(problems[2].ref_name, "sub/c.png");
  EXPECT_EQ(problems[2].src_names, std::vector<std::string>({"a.png", "b.png", "d.png"}));
  EXPECT_EQ(problems[3].num_auto, 3);
}

TEST(PatchMatchConfig, Errors) {
  EXPECT_THROW(ParsePatchMatchConfig({"a.png"}, "cfg"), InputError);
  EXPECT_THROW(ParsePatchMatchConfig({"a.png", "__auto__"}, "cfg"), InputError);
  EXPECT_THROW(ParsePatchMatchConfig({"a.png", "__auto__, x"}, "cfg"), InputError);
  EXPECT_THROW(ParsePatchMatchConfig({"a.png", "__auto__, 0"}, "cfg"), InputError);
  EXPECT_THROW(ParsePatchMatchConfig({"a.png", "b.png,,c.png"}, "cfg"), InputError);
}

TEST(PatchMatchConfig, WriteReadRoundTrip) {
  const std::string dir = testing::CreateTestDir();
  const std::vector<PatchMatchProblemSpec> problems = {
      {"a.png", Sources::kAuto, 20, {}}, {"b.png", Sources::kAll, 20, {}},
      {"c.png", Sources::kList, 20, {"a.png", "b.png"}}};
  WritePatchMatchConfig(dir + "/patch-match.cfg", problems);
  EXPECT_EQ(ReadTextLines(dir + "/patch-match.cfg"),
            std::vector<std::string>({"a.png", "__auto__, 20", "b.png", "__all__", "c.png",
                                      "a.png, b.png"}));
  const auto back = ReadPatchMatchConfig(dir + "/patch-match.cfg");
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].src_names, problems[2].src_names);
}

Workspace MakeWorkspace(const std::string& dir, const SparseModel& model) {
  CreateDirs(dir + "/images");
  WriteSparseModelBinary(dir + "/sparse", model);
  return Workspace(dir);
}

TEST(Workspace, PathsFollowColmap) {
  const std::string dir = testing::CreateTestDir();
  SparseModel model = testing::MakeGridModel(2, 5);
  model.images.at(2).name = "sub/img1.png";
  const Workspace ws = MakeWorkspace(dir, model);
  EXPECT_EQ(ws.DepthMapPath("sub/img1.png", InputType::kGeometric),
            dir + "/stereo/depth_maps/sub/img1.png.geometric.bin");
  EXPECT_EQ(ws.NormalMapPath("a.jpg", InputType::kPhotometric),
            dir + "/stereo/normal_maps/a.jpg.photometric.bin");
  EXPECT_EQ(ws.ConfidenceMapPath("a.jpg"), dir + "/stereo/confidence_maps/a.jpg.bin");
  ws.CreateStereoDirs();
  EXPECT_TRUE(DirExists(dir + "/stereo/depth_maps/sub"));
  EXPECT_TRUE(DirExists(dir + "/stereo/normal_maps/sub"));
  EXPECT_EQ(ws.ImageNames(), std::vector<std::string>({"img0.png", "sub/img1.png"}));
}

TEST(Workspace, MissingPartsAreNamed) {
  const std::string dir = testing::CreateTestDir();
  EXPECT_THROW(Workspace(dir + "/nope"), InputError);
  CreateDirs(dir + "/images");
  try {
    Workspace ws(dir);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), dir + "/sparse");
  }
  const Workspace ws = MakeWorkspace(dir, testing::MakeGridModel(2, 5));
  try {
    ws.CheckImagesExist();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("img0.png, img1.png"), std::string::npos) << e.what();
  }
}

TEST(Workspace, FusionConfigNamesAreChecked) {
  const std::string dir = testing::CreateTestDir();
  const Workspace ws = MakeWorkspace(dir, testing::MakeGridModel(2, 5));
  WriteFusionConfig(ws.FusionConfigPath(), {"img0.png", "img1.png"});
  EXPECT_EQ(ReadTextLines(ws.FusionConfigPath()), std::vector<std::string>({"img0.png", "img1.png"}));
  EXPECT_EQ(ws.ReadCheckedFusionConfig().size(), 2u);
  std::ofstream(ws.FusionConfigPath(), std::ios::app) << "# comment\n";
  try {
    ws.ReadCheckedFusionConfig();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), ws.FusionConfigPath());
    EXPECT_NE(std::string(e.what()).find("'# comment' is not in the sparse model"), std::string::npos);
  }
}

TEST(InputType, Parse) {
  EXPECT_EQ(ParseInputType("geometric"), InputType::kGeometric);
  EXPECT_EQ(ParseInputType("photometric"), InputType::kPhotometric);
  EXPECT_THROW(ParseInputType("foo"), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::bridge
