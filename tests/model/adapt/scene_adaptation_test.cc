#include "model/adapt/scene_adaptation.h"

#include <gtest/gtest.h>

#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// A few steps on one sample lower the self-supervised loss of that sample
// (stage 1 only: later stages centre their hypotheses on the winner of the
// stage before, so their loss jumps between steps), and the network is left
// in eval mode with finite weights.
TEST(AdaptNetwork, LowersTheSelfSupervisedLossOfItsScene) {
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 64, 96);
  torch::manual_seed(0);
  WtMvsNet net(WtMvsNetOptions::Tiny());
  net->eval();
  AdaptOptions options;
  options.num_steps = 12;
  options.learning_rate = 1e-3;
  options.stage_weights = {1.0, 0.0, 0.0};
  auto loss_now = [&] {
    const WtMvsNetOutput out = net->forward(b.images, b.K, b.E, b.depth_min, b.depth_max);
    return SelfSupervisedLoss(out, b.images, b.K, b.E, options).item<double>();
  };
  const double before = loss_now();
  const AdaptSample sample{b.images, b.K, b.E, b.depth_min.item<float>(), b.depth_max.item<float>()};
  const AdaptSummary summary =
      AdaptNetwork(options, 1, [&](size_t) { return sample; }, torch::Device(torch::kCPU), net);
  EXPECT_EQ(summary.steps, 12);
  EXPECT_FALSE(net->is_training());
  const double after = loss_now();
  EXPECT_LT(after, before * 0.995) << before << " -> " << after;
  for (const auto& p : net->parameters()) ASSERT_TRUE(torch::isfinite(p).all().item<bool>());
}

// Self-training: with the photometric weight 0, steps on labels (here the
// scene's true depth on the left half of the reference, unlabelled on the
// right) lower the cross-entropy against them.
TEST(AdaptNetwork, PseudoLabelsAloneLowerTheLossAgainstThem) {
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 64, 96);
  torch::manual_seed(0);
  WtMvsNet net(WtMvsNetOptions::Tiny());
  net->eval();
  AdaptOptions options;
  options.num_steps = 12;
  options.learning_rate = 1e-3;
  options.stage_weights = {1.0, 0.0, 0.0};
  options.photometric_weight = 0;
  options.pseudo_label_rounds = 1;
  torch::Tensor labels = b.depth.select(1, 0).clone();  // [1, H, W]
  labels.slice(2, 48, 96).zero_();
  auto loss_now = [&] {
    const WtMvsNetOutput out = net->forward(b.images, b.K, b.E, b.depth_min, b.depth_max);
    return PseudoLabelLoss(out, labels, options).item<double>();
  };
  const double before = loss_now();
  AdaptSample sample{b.images, b.K, b.E, b.depth_min.item<float>(), b.depth_max.item<float>()};
  sample.labels = labels;
  AdaptNetwork(options, 1, [&](size_t) { return sample; }, torch::Device(torch::kCPU), net);
  const double after = loss_now();
  EXPECT_LT(after, before * 0.99) << before << " -> " << after;  // no gradient without the labels
}

// Unlabelled pixels carry no loss (all-zero labels give 0); with the
// photometric weight 0 the adaptation loss is the weighted label loss.
TEST(PseudoLabelLoss, CountsOnlyLabelledPixels) {
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 64, 96);
  torch::manual_seed(0);
  WtMvsNet net(WtMvsNetOptions::Tiny());
  net->eval();
  torch::NoGradGuard no_grad;
  const WtMvsNetOutput out = net->forward(b.images, b.K, b.E, b.depth_min, b.depth_max);
  const AdaptOptions options;
  const torch::Tensor none = torch::zeros({1, 64, 96});
  EXPECT_EQ(PseudoLabelLoss(out, none, options).item<double>(), 0.0);
  const torch::Tensor left = b.depth.select(1, 0).clone();
  left.slice(2, 48, 96).zero_();
  const double on_left = PseudoLabelLoss(out, left, options).item<double>();
  EXPECT_GT(on_left, 0.0);
  AdaptSample sample{b.images, b.K, b.E, b.depth_min.item<float>(), b.depth_max.item<float>()};
  sample.labels = left;
  AdaptOptions labels_only = options;
  labels_only.photometric_weight = 0;
  labels_only.pseudo_label_rounds = 1;
  labels_only.pseudo_label_weight = 2.0;
  EXPECT_NEAR(AdaptationLoss(out, sample, labels_only).item<double>(), 2.0 * on_left, 1e-5 * on_left);
}

TEST(AdaptNetwork, ZeroStepsLeaveTheNetworkUnchanged) {
  torch::manual_seed(0);
  WtMvsNet net(WtMvsNetOptions::Tiny());
  const torch::Tensor before = net->parameters()[0].clone();
  const AdaptSummary summary =
      AdaptNetwork(AdaptOptions(), 1, [](size_t) -> AdaptSample { throw std::logic_error("not called"); },
                   torch::Device(torch::kCPU), net);
  EXPECT_EQ(summary.steps, 0);
  EXPECT_TRUE(torch::equal(before, net->parameters()[0]));
}

TEST(AdaptOptions, CheckNamesTheOption) {
  AdaptOptions options;
  options.crop_width = 100;
  try {
    options.Check();
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("WTMVS.adapt_crop_width"), std::string::npos) << e.what();
  }
  options = AdaptOptions();
  options.photometric_weight = 0;  // and no pseudo-labels: nothing to learn from
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options.pseudo_label_rounds = 1;
  EXPECT_NO_THROW(options.Check());
}

}  // namespace
}  // namespace wtmvs::model
