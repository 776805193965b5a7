#include "model/patch_ncc.h"

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "model/checkpoint.h"
#include "model/cost_volume.h"
#include "model/functional/warping.h"
#include "model/wtmvsnet.h"
#include "tests/model/model_testing.h"
#include "tests/testing/testing.h"

namespace wtmvs::model {
namespace {

TEST(PatchNcc, IsOneUnderGainAndOffsetMinusOneInvertedAndZeroOnFlatPatches) {
  torch::manual_seed(0);
  const torch::Tensor ref = torch::rand({1, 1, 12, 14});
  // Hypothesis 0: the same patch x 0.5 + 0.2; 1: inverted; 2: flat grey.
  const torch::Tensor warped =
      torch::stack({ref * 0.5 + 0.2, 1.0 - ref, torch::full_like(ref, 0.4)}, 2);  // [1, 1, 3, 12, 14]
  const torch::Tensor ncc = PatchNcc(ref, warped, 5);
  ASSERT_EQ(ncc.sizes(), torch::IntArrayRef({1, 1, 3, 12, 14}));
  EXPECT_GT(ncc.select(2, 0).min().item<float>(), 0.99f);
  EXPECT_LT(ncc.select(2, 1).max().item<float>(), -0.99f);
  EXPECT_LT(ncc.select(2, 2).abs().max().item<float>(), 1e-3f);
  EXPECT_TRUE(torch::isfinite(ncc).all().item<bool>());
  EXPECT_THROW(PatchNcc(ref, warped, 4), c10::Error);
}

TEST(PatchNcc, GreyAtScaleAveragesChannelsAndBlocks) {
  const torch::Tensor images = torch::arange(3 * 4 * 4, torch::kFloat32).view({1, 3, 4, 4});
  const torch::Tensor grey = GreyAtScale(images, 2);
  ASSERT_EQ(grey.sizes(), torch::IntArrayRef({1, 1, 2, 2}));
  // Channel mean at (y, x) is 16 + 4 y + x; the top-left 2x2 block averages to 18.5.
  EXPECT_FLOAT_EQ(grey[0][0][0][0].item<float>(), 18.5f);
}

TEST(PatchNcc, CostVolumeChannelPeaksAtTheTrueDepthOfATexturedPlane) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(1);
  const int64_t H = 32, W = 40;
  const double z0 = 4.0, f = 40, baseline = 0.4;  // disparity f b / z0 = 4 px
  const torch::Tensor K = torch::tensor({f, 0.0, 19.5, 0.0, f, 15.5, 0.0, 0.0, 1.0}, torch::kFloat32).view({1, 3, 3});
  torch::Tensor E_src = torch::eye(4).unsqueeze(0);
  E_src[0][0][3] = -baseline;
  const torch::Tensor grey = torch::rand({1, 1, H, W + 4});
  const torch::Tensor features = torch::randn({1, 8, H, W + 4});
  CostVolume volume(CostVolumeOptions(4).use_view_weights(false).ncc_window(5));
  EXPECT_EQ(volume->OutputChannels(), 5);
  const torch::Tensor hyp = InitialHypotheses(torch::tensor({2.f}), torch::tensor({8.f}), 25, H, W, DepthSampling::kInverse);
  std::vector<torch::Tensor> weights;
  auto ref = [&](const torch::Tensor& x) { return x.slice(3, 0, W).contiguous(); };
  auto src = [&](const torch::Tensor& x) { return x.slice(3, 4, W + 4).contiguous(); };
  const torch::Tensor cost =
      volume->forward(ref(features), {src(features)}, ProjectionMatrix(K, torch::eye(4).unsqueeze(0)),
                      {ProjectionMatrix(K, E_src)}, hyp, &weights, ref(grey), {src(grey)});
  ASSERT_EQ(cost.sizes(), torch::IntArrayRef({1, 5, 25, H, W}));
  // Rows 8..29 and columns whose patches stay clear of the left 4 (outside the source at z0).
  const torch::Tensor score = cost.select(1, 4).slice(2, 8, 30).slice(3, 8, W - 2).mean({2, 3}).squeeze(0);  // [D]
  EXPECT_NEAR(hyp[0][score.argmax().item<int64_t>()][0][0].item<float>(), z0, 0.25);
  EXPECT_GT(score.max().item<float>(), 0.9f);
  EXPECT_THROW(volume->forward(ref(features), {src(features)}, ProjectionMatrix(K, torch::eye(4).unsqueeze(0)),
                               {ProjectionMatrix(K, E_src)}, hyp, &weights),
               c10::Error);  // the grey images are required
}

// A checkpoint without the channel, loaded into a network with it (as
// `train --init_checkpoint ... --WTMVS.ncc_window 5` does), computes what the
// checkpoint's own network does; a plain load refuses the shapes.
TEST(PatchNcc, GrownCheckpointStartsWithIdenticalOutputs) {
  for (Regularizer regularizer : {Regularizer::kCostTransformer, Regularizer::kCnn3d}) {
    torch::manual_seed(2);
    const std::string dir = testing::CreateTestDir();
    WtMvsNetOptions options = WtMvsNetOptions::Tiny();
    options.regularizer = regularizer;
    WtMvsNet plain(options);
    SaveCheckpoint(dir + "/plain.ckpt", *plain, options);
    options.ncc_window = 3;
    WtMvsNet grown(options);
    EXPECT_THROW(LoadCheckpoint(dir + "/plain.ckpt", *grown), bridge::InputError);
    LoadCheckpoint(dir + "/plain.ckpt", *grown, /*grow_input_channels=*/true);
    plain->eval();
    grown->eval();
    torch::NoGradGuard no_grad;
    const testing::SyntheticBatch batch = testing::MakeSyntheticBatch(3, 32, 48);
    const auto a = plain->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
    const auto b = grown->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
    for (size_t s = 0; s < a.stages.size(); ++s) {
      EXPECT_TRUE(torch::allclose(a.stages[s].prob, b.stages[s].prob, 1e-5, 1e-6)) << RegularizerName(regularizer);
    }
    EXPECT_TRUE(torch::allclose(a.depth, b.depth, 1e-5, 1e-6));
    // Saved and read back, the grown network keeps its option.
    SaveCheckpoint(dir + "/grown.ckpt", *grown, options);
    EXPECT_EQ(ReadCheckpointInfo(dir + "/grown.ckpt").options.ncc_window, 3);
  }
}

}  // namespace
}  // namespace wtmvs::model
