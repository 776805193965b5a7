#include "model/train/trainer.h"

#include <gtest/gtest.h>

#include "colmap_bridge/file_utils.h"
#include "model/checkpoint.h"
#include "tests/model/model_testing.h"
#include "tests/testing/testing.h"

namespace wtmvs::train {
namespace {

TrainOptions TinyRun(const std::string& root) {
  TrainOptions options;
  options.dataset_type = "blendedmvs";
  options.dataset_path = root + "/data";
  options.output_path = root + "/out";
  options.data.num_views = 3;
  options.data.height = 32;
  options.data.width = 48;
  options.network = model::WtMvsNetOptions::Tiny();
  options.num_epochs = 2;
  options.max_steps_per_epoch = 3;
  options.lr_milestones = {1};
  return options;
}

TEST(Trainer, LearningRateSchedule) {
  TrainOptions options;
  EXPECT_DOUBLE_EQ(LearningRate(options, 0), 1e-3);
  EXPECT_DOUBLE_EQ(LearningRate(options, 6), 5e-4);
  EXPECT_DOUBLE_EQ(LearningRate(options, 13), 1.25e-4);
}

TEST(Trainer, TrainsCheckpointsEveryEpochAndResumes) {
  const std::string root = testing::CreateTestDir();
  testing::WriteBlendedMvsScene(root + "/data", "scene", 4, 40, 56, 5);
  TrainOptions options = TinyRun(root);
  const TrainSummary first = Train(options);
  EXPECT_EQ(first.epochs_done, 2);
  EXPECT_EQ(first.steps_done, 6);
  EXPECT_TRUE(bridge::FileExists(root + "/out/model_000001.ckpt"));
  EXPECT_TRUE(bridge::FileExists(root + "/out/model_000002.ckpt"));
  EXPECT_EQ(model::ReadCheckpointInfo(root + "/out/last.ckpt").state.step, 6);

  options.num_epochs = 3;
  options.resume = true;
  const TrainSummary resumed = Train(options);
  EXPECT_EQ(resumed.epochs_done, 3);
  EXPECT_EQ(resumed.steps_done, 9);  // continued, not restarted
  EXPECT_EQ(model::ReadCheckpointInfo(root + "/out/model_000003.ckpt").state.epoch, 3);
}

TEST(Trainer, StopRequestWritesACheckpoint) {
  const std::string root = testing::CreateTestDir();
  testing::WriteBlendedMvsScene(root + "/data", "scene", 4, 40, 56, 6);
  TrainOptions options = TinyRun(root);
  int calls = 0;
  const TrainSummary summary = Train(options, [&](const StepStats& stats) {
    EXPECT_TRUE(std::isfinite(stats.loss));
    EXPECT_GE(stats.within_1pct, 0);
    if (++calls == 2) RequestStop();
    return true;
  });
  EXPECT_TRUE(summary.interrupted);
  EXPECT_EQ(summary.steps_done, 2);
  EXPECT_EQ(model::ReadCheckpointInfo(root + "/out/interrupted.ckpt").state.step, 2);
}

TEST(Trainer, BadOptionsAreRejected) {
  TrainOptions options;
  EXPECT_THROW(options.Check(), std::invalid_argument);  // no paths
  options = TinyRun("/tmp/x");
  options.data.num_views = 1;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::train
