#include "model/checkpoint.h"

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "model/wtmvsnet.h"
#include "tests/model/model_testing.h"
#include "tests/testing/testing.h"

namespace wtmvs::model {
namespace {

TEST(Checkpoint, SaveLoadRoundTripGivesIdenticalOutputs) {
  torch::manual_seed(1);
  const std::string dir = testing::CreateTestDir();
  const WtMvsNetOptions options = WtMvsNetOptions::Tiny();
  WtMvsNet a(options);
  SaveCheckpoint(dir + "/a.ckpt", *a, options, {3, 120});
  const CheckpointInfo info = ReadCheckpointInfo(dir + "/a.ckpt");
  EXPECT_EQ(info.state.epoch, 3);
  EXPECT_EQ(info.state.step, 120);
  EXPECT_EQ(info.options.Serialize(), options.Serialize());

  torch::manual_seed(2);
  WtMvsNet b(info.options);
  LoadCheckpoint(dir + "/a.ckpt", *b);
  a->eval();
  b->eval();
  torch::NoGradGuard no_grad;
  const testing::SyntheticBatch batch = testing::MakeSyntheticBatch(3, 32, 48);
  const auto out_a = a->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  const auto out_b = b->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  EXPECT_TRUE(torch::equal(out_a.depth, out_b.depth));
  EXPECT_TRUE(torch::equal(out_a.stages[0].prob, out_b.stages[0].prob));

  SaveCheckpoint(dir + "/half.ckpt", *a, options, {}, /*half_precision=*/true);
  EXPECT_LT(testing::ReadBytes(dir + "/half.ckpt").size(), testing::ReadBytes(dir + "/a.ckpt").size());
  WtMvsNet c(options);
  LoadCheckpoint(dir + "/half.ckpt", *c);
  c->eval();
  const auto out_c = c->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  EXPECT_TRUE(torch::allclose(out_c.stages[0].prob, out_a.stages[0].prob, 1e-2, 1e-2));
}

TEST(Checkpoint, MismatchesAreClearErrors) {
  const std::string dir = testing::CreateTestDir();
  WtMvsNetOptions options = WtMvsNetOptions::Tiny();
  WtMvsNet tiny(options);
  SaveCheckpoint(dir + "/tiny.ckpt", *tiny, options);
  options.use_wet = false;
  WtMvsNet no_wet(options);
  try {
    LoadCheckpoint(dir + "/tiny.ckpt", *no_wet);
    FAIL();
  } catch (const bridge::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not used by the network"), std::string::npos) << e.what();
  }
  options = WtMvsNetOptions::Tiny();
  options.fpn_base_channels = 8;
  options.wet_num_heads = 4;
  WtMvsNet wider(options);
  try {
    LoadCheckpoint(dir + "/tiny.ckpt", *wider);
    FAIL();
  } catch (const bridge::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("has shape"), std::string::npos) << e.what();
  }
  testing::WriteBytes(dir + "/junk.ckpt", {1, 2, 3, 4});
  EXPECT_THROW(ReadCheckpointInfo(dir + "/junk.ckpt"), bridge::InputError);
}

}  // namespace
}  // namespace wtmvs::model
