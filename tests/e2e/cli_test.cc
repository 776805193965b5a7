// The colmap-wtmvs binary as a user runs it.
#include <gtest/gtest.h>

#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/sparse_model.h"
#include "tests/testing/testing.h"

namespace wtmvs {
namespace {

const std::string kCli = WTMVS_CLI_PATH;

TEST(Cli, HelpAndUsageErrors) {
  std::string out;
  EXPECT_EQ(testing::RunCommand(kCli + " help", &out), 0);
  EXPECT_NE(out.find("view_selection"), std::string::npos);
  EXPECT_EQ(testing::RunCommand(kCli + " frobnicate", &out), 2);
  EXPECT_NE(out.find("unknown command 'frobnicate'"), std::string::npos);
  EXPECT_EQ(testing::RunCommand(kCli + " synth", &out), 2);
  EXPECT_NE(out.find("workspace_path"), std::string::npos);
  EXPECT_EQ(testing::RunCommand(kCli + " synth --help", &out), 0);
  EXPECT_NE(out.find("--Synth.num_images arg (=10)"), std::string::npos) << out;
  EXPECT_EQ(testing::RunCommand(kCli + " version", &out), 0);
  EXPECT_NE(out.find("LibTorch"), std::string::npos);
}

TEST(Cli, SynthConvertAndSelectViews) {
  const std::string dir = testing::CreateTestDir();
  std::string out;
  ASSERT_EQ(testing::RunCommand(kCli + " synth --workspace_path " + dir +
                                    "/ws --Synth.num_images 4 --Synth.width 64 --Synth.height 48",
                                &out),
            0)
      << out;
  ASSERT_EQ(testing::RunCommand(kCli + " model_converter --input_path " + dir +
                                    "/ws/sparse --output_path " + dir + "/txt --output_type TXT",
                                &out),
            0)
      << out;
  EXPECT_EQ(bridge::ReadSparseModelText(dir + "/txt").images.size(), 4u);
  ASSERT_EQ(testing::RunCommand(kCli + " view_selection --workspace_path " + dir +
                                    "/ws --WTMVS.num_src_images 2 --WTMVS.view_selection mvsnet",
                                &out),
            0)
      << out;
  EXPECT_NE(out.find("view_000.png"), std::string::npos);
  EXPECT_NE(out.find("(track points)"), std::string::npos);
  EXPECT_EQ(testing::RunCommand(kCli + " view_selection --workspace_path " + dir +
                                    "/ws --WTMVS.view_selection best",
                                &out),
            2);
  EXPECT_NE(out.find("unknown view selection rule 'best'"), std::string::npos);
  EXPECT_EQ(testing::RunCommand(kCli + " view_selection --workspace_path " + dir + "/missing", &out), 1);
  EXPECT_NE(out.find(dir + "/missing: workspace folder does not exist"), std::string::npos) << out;
}

}  // namespace
}  // namespace wtmvs
