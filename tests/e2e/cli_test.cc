// The colmap-wtmvs binary as a user runs it.
#include <gtest/gtest.h>

#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/sparse_model.h"
#include "tests/model/model_testing.h"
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

namespace wtmvs {
namespace {

const std::string kTrainArgs =
    " --WTMVS.preset tiny --Train.num_views 3 --Train.height 32 --Train.width 48 --Train.log_every 1";

TEST(Cli, TrainWritesCheckpointsAndStopsCleanlyOnSigint) {
  const std::string dir = testing::CreateTestDir();
  testing::WriteBlendedMvsScene(dir + "/data", "scene", 4, 40, 56, 4);
  std::string out;
  ASSERT_EQ(testing::RunCommand(kCli + " train --dataset_path " + dir + "/data --output_path " + dir +
                                    "/out --Train.num_epochs 1 --Train.max_steps_per_epoch 2" + kTrainArgs,
                                &out),
            0)
      << out;
  EXPECT_TRUE(bridge::FileExists(dir + "/out/model_000001.ckpt")) << out;
  EXPECT_NE(out.find("ETA"), std::string::npos) << out;

  // SIGINT after the first step: checkpoint and exit 0.
  const std::string script =
      "(" + kCli + " train --dataset_path " + dir + "/data --output_path " + dir +
      "/out2 --Train.num_epochs 50" + kTrainArgs + " > " + dir + "/log 2>&1 & pid=$!; " +
      "for i in $(seq 600); do grep -q 'step 1/' " + dir + "/log && break; sleep 0.1; done; " +
      "kill -INT $pid; wait $pid)";
  EXPECT_EQ(testing::RunCommand(script, &out), 0) << out;
  EXPECT_TRUE(bridge::FileExists(dir + "/out2/interrupted.ckpt"));
  EXPECT_TRUE(bridge::FileExists(dir + "/out2/last.optim"));
  EXPECT_EQ(testing::RunCommand(kCli + " train --dataset_path " + dir + "/missing --output_path " + dir + "/o3" +
                                    kTrainArgs,
                                &out),
            1);
  EXPECT_NE(out.find(dir + "/missing"), std::string::npos) << out;
}

}  // namespace
}  // namespace wtmvs
