// The tiny preset must be able to learn: on one small rendered scene the loss
// falls by a set factor within a bounded number of Adam steps.
#include <gtest/gtest.h>

#include "model/losses.h"
#include "model/wtmvsnet.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

TEST(Overfit, TinyPresetLearnsOneScene) {
  torch::manual_seed(0);
  WtMvsNet net(WtMvsNetOptions::Tiny());
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(2e-3));
  const testing::SyntheticBatch b = testing::MakeSyntheticBatch(3, 32, 48, 3);
  LossOptions loss_options;
  loss_options.geo_weight = 0.5;
  double first = 0, last = 0;
  const int steps = 80;
  for (int step = 0; step < steps; ++step) {
    adam.zero_grad();
    const WtMvsNetOutput out = net->forward(b.images, b.K, b.E, b.depth_min, b.depth_max);
    const LossTerms loss = WtMvsNetLoss(out, b.depth, b.K, b.E, loss_options);
    loss.total.backward();
    adam.step();
    if (step == 0) first = loss.total.item<double>();
    last = loss.total.item<double>();
  }
  EXPECT_LT(last, first / 2) << "loss " << first << " -> " << last << " in " << steps << " steps";
}

}  // namespace
}  // namespace wtmvs::model
