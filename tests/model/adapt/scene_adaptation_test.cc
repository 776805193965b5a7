#include "model/adapt/scene_adaptation.h"

#include <gtest/gtest.h>

#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

// A small scene as one sample, a tiny network in eval mode, and options for
// 12 steps at stage 1 only (later stages centre their hypotheses on the
// winner of the stage before, so their loss jumps between steps).
struct TinyScene {
  testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 64, 96);
  WtMvsNet net{nullptr};
  AdaptOptions options;
  AdaptSample sample{b.images, b.K, b.E, b.depth_min.item<float>(), b.depth_max.item<float>()};

  TinyScene() {
    torch::manual_seed(0);
    net = WtMvsNet(WtMvsNetOptions::Tiny());
    net->eval();
    options.num_steps = 12;
    options.learning_rate = 1e-3;
    options.stage_weights = {1.0, 0.0, 0.0};
  }
  WtMvsNetOutput Forward() { return net->forward(b.images, b.K, b.E, b.depth_min, b.depth_max); }
  AdaptSummary Adapt() {
    return AdaptNetwork(options, 1, [&](size_t) { return sample; }, torch::Device(torch::kCPU), net);
  }
};

// A few steps on one sample lower the self-supervised loss of that sample,
// and the network is left in eval mode with finite weights.
TEST(AdaptNetwork, LowersTheSelfSupervisedLossOfItsScene) {
  TinyScene scene;
  const testing::SyntheticBatch& b = scene.b;
  auto loss_now = [&] { return SelfSupervisedLoss(scene.Forward(), b.images, b.K, b.E, scene.options).item<double>(); };
  const double before = loss_now();
  EXPECT_EQ(scene.Adapt().steps, 12);
  EXPECT_FALSE(scene.net->is_training());
  const double after = loss_now();
  EXPECT_LT(after, before * 0.995) << before << " -> " << after;
  for (const auto& p : scene.net->parameters()) ASSERT_TRUE(torch::isfinite(p).all().item<bool>());
}

// Self-training: with the photometric weight 0, steps on labels (here the
// scene's true depth on the left half of the reference, unlabelled on the
// right) lower the cross-entropy against them.
TEST(AdaptNetwork, PseudoLabelsAloneLowerTheLossAgainstThem) {
  TinyScene scene;
  scene.options.photometric_weight = 0;
  scene.options.pseudo_label_rounds = 1;
  scene.sample.labels = scene.b.depth.select(1, 0).clone();  // [1, H, W]
  scene.sample.labels.slice(2, 48, 96).zero_();
  auto loss_now = [&] { return PseudoLabelLoss(scene.Forward(), scene.sample.labels, scene.options).item<double>(); };
  const double before = loss_now();
  scene.Adapt();
  const double after = loss_now();
  EXPECT_LT(after, before * 0.99) << before << " -> " << after;  // no gradient without the labels
}

// Unlabelled pixels carry no loss (all-zero labels give 0); with the
// photometric weight 0 the adaptation loss is the weighted label loss.
TEST(PseudoLabelLoss, CountsOnlyLabelledPixels) {
  TinyScene scene;
  torch::NoGradGuard no_grad;
  const WtMvsNetOutput out = scene.Forward();
  const AdaptOptions options;
  EXPECT_EQ(PseudoLabelLoss(out, torch::zeros({1, 64, 96}), options).item<double>(), 0.0);
  scene.sample.labels = scene.b.depth.select(1, 0).clone();
  scene.sample.labels.slice(2, 48, 96).zero_();
  const double on_left = PseudoLabelLoss(out, scene.sample.labels, options).item<double>();
  EXPECT_GT(on_left, 0.0);
  AdaptOptions labels_only = options;
  labels_only.photometric_weight = 0;
  labels_only.pseudo_label_rounds = 1;
  labels_only.pseudo_label_weight = 2.0;
  EXPECT_NEAR(AdaptationLoss(out, scene.sample, labels_only).item<double>(), 2.0 * on_left, 1e-5 * on_left);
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
