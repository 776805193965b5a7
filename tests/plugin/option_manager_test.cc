#include "plugin/option_manager.h"

#include <fstream>

#include <gtest/gtest.h>

#include "colmap_bridge/file_utils.h"
#include "tests/testing/testing.h"

namespace wtmvs::plugin {
namespace {

using Args = testing::Argv;

TEST(OptionManager, DefaultsCommandLineAndProjectFile) {
  const std::string dir = testing::CreateTestDir();
  std::ofstream(dir + "/project.ini") << "workspace_path=/from/ini\n[WTMVS]\nnum_src_images=7\ndepth_min=0.5\n";
  std::string workspace;
  int num_src = 4;
  double depth_min = -1, depth_max = -1;
  OptionManager manager("test");
  manager.AddRequiredOption("workspace_path", &workspace, "");
  manager.AddDefaultOption("WTMVS.num_src_images", &num_src, "");
  manager.AddDefaultOption("WTMVS.depth_min", &depth_min, "");
  manager.AddDefaultOption("WTMVS.depth_max", &depth_max, "");
  Args args({"test", "--project_path", dir + "/project.ini", "--WTMVS.num_src_images", "3"});
  ASSERT_TRUE(manager.Parse(args.argc(), args.argv()));
  EXPECT_EQ(workspace, "/from/ini");
  EXPECT_EQ(num_src, 3);  // the command line wins
  EXPECT_EQ(depth_min, 0.5);
  EXPECT_EQ(depth_max, -1);
  manager.Write(dir + "/written.ini");
  const auto lines = bridge::ReadTextLines(dir + "/written.ini");
  EXPECT_NE(std::find(lines.begin(), lines.end(), "num_src_images=3"), lines.end());
  EXPECT_NE(std::find(lines.begin(), lines.end(), "[WTMVS]"), lines.end());
}

TEST(OptionManager, ErrorsAreReadable) {
  std::string workspace;
  int n = 1;
  OptionManager manager("dense");
  manager.AddRequiredOption("workspace_path", &workspace, "");
  manager.AddDefaultOption("WTMVS.num_src_images", &n, "");
  Args missing({"dense"});
  EXPECT_THROW(manager.Parse(missing.argc(), missing.argv()), std::invalid_argument);
  OptionManager manager2("dense");
  manager2.AddDefaultOption("WTMVS.num_src_images", &n, "");
  Args bad({"dense", "--WTMVS.num_src_images", "many"});
  try {
    manager2.Parse(bad.argc(), bad.argv());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("num_src_images"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("colmap-wtmvs dense --help"), std::string::npos);
  }
  OptionManager manager3("dense");
  Args unknown({"dense", "--WTMVS.nope", "1"});
  EXPECT_THROW(manager3.Parse(unknown.argc(), unknown.argv()), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::plugin
