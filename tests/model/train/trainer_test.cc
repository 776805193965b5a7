#include "model/train/trainer.h"

#include <gtest/gtest.h>

#include "colmap_bridge/file_utils.h"
#include "model/checkpoint.h"
#include "model/wtmvsnet.h"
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

// Parameter `name` of a checkpoint, loaded into a Tiny network.
torch::Tensor CheckpointParameter(const std::string& path, const std::string& name) {
  model::WtMvsNet net(model::WtMvsNetOptions::Tiny());
  model::LoadCheckpoint(path, *net);
  return net->named_parameters()[name].clone();
}

TEST(Trainer, WeightAverageIsWrittenBesideEachCheckpointAndResumes) {
  const std::string root = testing::CreateTestDir();
  testing::WriteBlendedMvsScene(root + "/data", "scene", 4, 40, 56, 7);
  torch::manual_seed(3);
  model::WtMvsNet init(model::WtMvsNetOptions::Tiny());
  model::SaveCheckpoint(root + "/init.ckpt", *init, model::WtMvsNetOptions::Tiny());
  TrainOptions options = TinyRun(root);
  options.init_checkpoint = root + "/init.ckpt";
  options.num_epochs = 1;
  options.max_steps_per_epoch = 1;
  options.ema_decay = 0.75;
  Train(options);
  EXPECT_EQ(EmaCheckpointPath(root + "/out/model_000001.ckpt"), root + "/out/model_000001.ema.ckpt");
  ASSERT_TRUE(bridge::FileExists(root + "/out/model_000001.ema.ckpt"));
  ASSERT_TRUE(bridge::FileExists(root + "/out/last.ema.ckpt"));
  // One step: ema = 0.75 * initial + 0.25 * trained, for every parameter.
  int compared = 0;
  for (const auto& item : init->named_parameters()) {
    const torch::Tensor w0 = item.value().detach();
    const torch::Tensor w1 = CheckpointParameter(root + "/out/model_000001.ckpt", item.key());
    const torch::Tensor ema = CheckpointParameter(root + "/out/model_000001.ema.ckpt", item.key());
    EXPECT_TRUE(torch::allclose(ema, 0.75 * w0 + 0.25 * w1, 1e-5, 1e-6)) << item.key();
    if (!torch::equal(w0, w1)) ++compared;
  }
  EXPECT_GT(compared, 0);  // the step changed weights, so the test can tell the three apart

  // Resuming continues the average from last.ema.ckpt.
  const std::string first_name = init->named_parameters().begin()->key();
  const torch::Tensor ema1 = CheckpointParameter(root + "/out/last.ema.ckpt", first_name);
  options.num_epochs = 2;
  options.resume = true;
  Train(options);
  const torch::Tensor w2 = CheckpointParameter(root + "/out/model_000002.ckpt", first_name);
  const torch::Tensor ema2 = CheckpointParameter(root + "/out/model_000002.ema.ckpt", first_name);
  EXPECT_TRUE(torch::allclose(ema2, 0.75 * ema1 + 0.25 * w2, 1e-5, 1e-6));

  options.ema_decay = 1.0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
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
