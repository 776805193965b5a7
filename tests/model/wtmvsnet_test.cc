#include "model/wtmvsnet.h"

#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

TEST(Hypotheses, InitialAndRefinedStayInTheRange) {
  const torch::Tensor lo = torch::tensor({2.f}), hi = torch::tensor({10.f});
  const torch::Tensor lin = InitialHypotheses(lo, hi, 5, 3, 4, DepthSampling::kLinear);
  EXPECT_EQ(lin.sizes(), torch::IntArrayRef({1, 5, 3, 4}));
  EXPECT_FLOAT_EQ(lin[0][1][2][3].item<float>(), 4.f);
  const torch::Tensor inv = InitialHypotheses(lo, hi, 5, 1, 1, DepthSampling::kInverse);
  EXPECT_FLOAT_EQ(inv[0][4][0][0].item<float>(), 10.f);
  EXPECT_NEAR(1 / inv[0][2][0][0].item<float>(), (0.5 + 0.1) / 2, 1e-6);
  torch::Tensor depth = torch::tensor({2.1f, 6.f, 9.9f}).view({1, 1, 3});
  const torch::Tensor ref = RefinedHypotheses(depth, lo, hi, 4, torch::tensor({0.5f}));
  EXPECT_FLOAT_EQ(ref[0][0][0][0].item<float>(), 2.f);       // shifted up to the minimum
  EXPECT_FLOAT_EQ(ref[0][0][0][1].item<float>(), 5.25f);     // centred: 6 - 1.5 * 0.5
  EXPECT_FLOAT_EQ(ref[0][3][0][2].item<float>(), 10.f);      // shifted down to the maximum
}

TEST(ReadDepth, WinnerTakeAllAndConfidence) {
  const torch::Tensor prob = torch::tensor({0.1f, 0.6f, 0.2f, 0.1f, 0.0f}).view({1, 5, 1, 1});
  const torch::Tensor hyp = torch::arange(1, 6, torch::kFloat32).view({1, 5, 1, 1});
  const DepthReadout r = ReadDepth(prob, hyp);
  EXPECT_FLOAT_EQ(r.depth.item<float>(), 2.f);
  EXPECT_FLOAT_EQ(r.confidence.item<float>(), 0.6f);
  EXPECT_NEAR(r.confidence_sum4.item<float>(), 1.0f, 1e-6);  // indices 0..3
  EXPECT_NEAR(r.expected_depth.item<float>(), 0.1 + 1.2 + 0.6 + 0.4, 1e-6);
}

class WtMvsNetSizes : public ::testing::TestWithParam<std::tuple<Regularizer, bool, int>> {};

TEST_P(WtMvsNetSizes, ArbitrarySizesGiveDepthOfTheInputSizeWithinTheRange) {
  torch::NoGradGuard no_grad;
  WtMvsNetOptions options = WtMvsNetOptions::Tiny();
  options.regularizer = std::get<0>(GetParam());
  options.use_wet = std::get<1>(GetParam());
  const int views = std::get<2>(GetParam());
  WtMvsNet net(options);
  net->eval();
  const testing::SyntheticBatch batch = testing::MakeSyntheticBatch(views, 100, 130);
  const WtMvsNetOutput out = net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  ASSERT_EQ(out.depth.sizes(), torch::IntArrayRef({1, 100, 130}));
  ASSERT_EQ(out.confidence.sizes(), torch::IntArrayRef({1, 100, 130}));
  ASSERT_EQ(out.stages.size(), 3u);
  EXPECT_EQ(out.stages[0].prob.size(1), options.num_depths[0]);
  EXPECT_GE(out.depth.min().item<float>(), batch.depth_min.item<float>() - 1e-4);
  EXPECT_LE(out.depth.max().item<float>(), batch.depth_max.item<float>() + 1e-4);
  EXPECT_TRUE(torch::isfinite(out.confidence).all().item<bool>());
  EXPECT_EQ(out.pass_a_depth.defined(), options.use_wet);
  // Every confidence rule gives a map of the output size in [0, 1].
  for (const char* rule : {"final", "sum4", "stages"}) {
    const torch::Tensor c = ConfidenceMap(out, rule);
    ASSERT_EQ(c.sizes(), torch::IntArrayRef({1, 100, 130})) << rule;
    EXPECT_GE(c.min().item<float>(), 0.f) << rule;
    EXPECT_LE(c.max().item<float>(), 1.f + 1e-5) << rule;
  }
  // The product over stages is never above the final stage's mass.
  EXPECT_TRUE((ConfidenceMap(out, "stages") <= ConfidenceMap(out, "sum4") + 1e-6).all().item<bool>());
  EXPECT_THROW(ConfidenceMap(out, "max"), std::invalid_argument);
}

// Per-view FPN features (a dense run's cache): the views given are not put
// through the FPN again, and the output is bit for bit forward's; features
// taken from one reference's run serve another with the views reordered.
TEST(WtMvsNet, GivenViewFeaturesGiveTheSameOutput) {
  torch::NoGradGuard no_grad;
  WtMvsNet net(WtMvsNetOptions::Tiny());
  net->eval();
  const testing::SyntheticBatch batch = testing::MakeSyntheticBatch(3, 62, 81);  // padded to 64 x 84
  const WtMvsNetOutput plain = net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max);
  std::vector<ViewFeatures> features(3);
  const WtMvsNetOutput filled =
      net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max, &features);
  EXPECT_TRUE(torch::equal(filled.depth, plain.depth));
  EXPECT_TRUE(torch::equal(filled.confidence, plain.confidence));
  for (const ViewFeatures& f : features) {
    ASSERT_EQ(f.size(), 3u);
    EXPECT_EQ(f[0].sizes(), torch::IntArrayRef({1, 4 * f[2].size(1), 16, 21}));
    EXPECT_EQ(f[2].sizes(), torch::IntArrayRef({1, f[2].size(1), 64, 84}));
  }
  // View 1 as the reference, its sources 0 and 2: view 0's and 1's features given, 2's computed again.
  const torch::Tensor order = torch::tensor({1, 0, 2});
  auto reordered = [&](const torch::Tensor& t) { return t.index_select(1, order); };
  const WtMvsNetOutput other =
      net->forward(reordered(batch.images), reordered(batch.K), reordered(batch.E), batch.depth_min, batch.depth_max);
  std::vector<ViewFeatures> given = {features[1], features[0], {}};
  const WtMvsNetOutput reused = net->forward(reordered(batch.images), reordered(batch.K), reordered(batch.E),
                                             batch.depth_min, batch.depth_max, &given);
  EXPECT_TRUE(torch::equal(reused.depth, other.depth));
  EXPECT_TRUE(torch::equal(given[2][0], features[2][0]));
  EXPECT_FALSE(torch::equal(other.depth, plain.depth));  // a different reference: a different map
  // Not for training, nor with one entry missing.
  std::vector<ViewFeatures> two(2);
  EXPECT_THROW(net->forward(batch.images, batch.K, batch.E, batch.depth_min, batch.depth_max, &two), c10::Error);
}

TEST(ConfidenceMap, StagesMultiplyTheirMassAtTheOutputSize) {
  WtMvsNetOutput out;
  for (const auto& [size, mass] : {std::pair<int64_t, float>{2, 0.5f}, {4, 0.8f}}) {
    StageOutput stage;
    stage.readout.depth = torch::ones({1, size, size});
    stage.readout.confidence = torch::full({1, size, size}, 0.3f);
    stage.readout.confidence_sum4 = torch::full({1, size, size}, mass);
    out.stages.push_back(stage);
  }
  out.stages[0].readout.confidence_sum4[0][0][0] = 0.1f;  // one coarse pixel: the top-left 2x2 of the output
  out.depth = torch::ones({1, 3, 3});                     // output cropped from the padded 4x4
  out.confidence = out.stages.back().readout.confidence.slice(1, 0, 3).slice(2, 0, 3);
  const torch::Tensor c = ConfidenceMap(out, "stages");
  ASSERT_EQ(c.sizes(), torch::IntArrayRef({1, 3, 3}));
  EXPECT_NEAR(c[0][0][0].item<float>(), 0.08f, 1e-6);
  EXPECT_NEAR(c[0][1][1].item<float>(), 0.08f, 1e-6);
  EXPECT_NEAR(c[0][2][2].item<float>(), 0.4f, 1e-6);
  EXPECT_NEAR(ConfidenceMap(out, "sum4")[0][0][0].item<float>(), 0.8f, 1e-6);
  EXPECT_NEAR(ConfidenceMap(out, "final")[0][2][2].item<float>(), 0.3f, 1e-6);
}

TEST(DepthMap, ReadOutsOfTheFinalStageCroppedToTheOutputSize) {
  // One stage over a padded 1x3 grid, the output 1x2: pixel 0 peaked at index
  // 1, pixel 1 with its winner at the first hypothesis, pixel 2 cropped.
  StageOutput stage;
  stage.prob = torch::stack({torch::tensor({0.1f, 0.6f, 0.2f, 0.1f, 0.0f}), torch::tensor({0.5f, 0.3f, 0.1f, 0.1f, 0.0f}),
                             torch::tensor({0.2f, 0.2f, 0.2f, 0.2f, 0.2f})},
                            1)
                   .view({1, 5, 1, 3});
  stage.hypotheses = torch::arange(1, 6, torch::kFloat32).view({1, 5, 1, 1}).expand({1, 5, 1, 3}).contiguous();
  stage.readout = ReadDepth(stage.prob, stage.hypotheses);
  WtMvsNetOutput out;
  out.stages.push_back(stage);
  out.depth = stage.readout.depth.slice(2, 0, 2);
  const torch::Tensor wta = DepthMap(out, "wta"), local = DepthMap(out, "local"), mean = DepthMap(out, "expectation");
  ASSERT_EQ(local.sizes(), torch::IntArrayRef({1, 1, 2}));
  ASSERT_EQ(mean.sizes(), torch::IntArrayRef({1, 1, 2}));
  EXPECT_FLOAT_EQ(wta[0][0][0].item<float>(), 2.f);
  EXPECT_NEAR(local[0][0][0].item<float>(), (0.1 * 1 + 0.6 * 2 + 0.2 * 3) / 0.9, 1e-6);
  // Winner at the first hypothesis: only it and the next one count.
  EXPECT_NEAR(local[0][0][1].item<float>(), (0.5 * 1 + 0.3 * 2) / 0.8, 1e-6);
  EXPECT_NEAR(mean[0][0][0].item<float>(), 0.1 + 1.2 + 0.6 + 0.4, 1e-6);
  EXPECT_THROW(DepthMap(out, "median"), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Variants, WtMvsNetSizes,
                         ::testing::Values(std::make_tuple(Regularizer::kCostTransformer, true, 2),
                                           std::make_tuple(Regularizer::kCostTransformer, true, 5),
                                           std::make_tuple(Regularizer::kCnn3d, true, 3),
                                           std::make_tuple(Regularizer::kCostTransformer, false, 3)));

TEST(WtMvsNetOptions, SerializeRoundTripAndChecks) {
  WtMvsNetOptions o = WtMvsNetOptions::Tiny();
  o.regularizer = Regularizer::kCnn3d;
  o.stage1_sampling = DepthSampling::kInverse;
  o.ct_window = {1, 2, 3};
  const WtMvsNetOptions back = WtMvsNetOptions::Deserialize(o.Serialize());
  EXPECT_EQ(back.Serialize(), o.Serialize());
  EXPECT_EQ(WtMvsNetOptions::Paper().num_depths, std::vector<int>({48, 32, 8}));
  o.num_groups = 3;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  EXPECT_THROW(WtMvsNetOptions::Deserialize("nope=1\n"), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::model
