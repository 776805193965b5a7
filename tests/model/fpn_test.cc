#include "model/fpn.h"

#include <gtest/gtest.h>

#include "model/functional/batch_norm_relu.h"
#include "tests/model/model_testing.h"

namespace wtmvs::model {
namespace {

TEST(FeatureNet, ThreeScalesOfTheDocumentedShapes) {
  FeatureNet fpn(FeatureNetOptions(4));
  const std::vector<torch::Tensor> f = fpn->forward(torch::rand({2, 3, 16, 24}));
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].sizes(), torch::IntArrayRef({2, 16, 4, 6}));
  EXPECT_EQ(f[1].sizes(), torch::IntArrayRef({2, 8, 8, 12}));
  EXPECT_EQ(f[2].sizes(), torch::IntArrayRef({2, 4, 16, 24}));
}

TEST(FeatureNet, InferenceImageByImageEqualsTheBatch) {
  torch::manual_seed(1);
  FeatureNet fpn(FeatureNetOptions(4));
  fpn->eval();
  const torch::Tensor images = torch::rand({3, 3, 32, 40});
  const std::vector<torch::Tensor> batched = fpn->forward(images);  // autograd on: the whole batch at once
  std::vector<torch::Tensor> single;
  {
    torch::NoGradGuard no_grad;  // one image at a time
    single = fpn->forward(images);
  }
  ASSERT_EQ(single.size(), batched.size());
  for (size_t s = 0; s < single.size(); ++s) {
    ASSERT_EQ(single[s].sizes(), batched[s].sizes());
    EXPECT_TRUE(torch::allclose(single[s], batched[s].detach(), 1e-4, 1e-5)) << "scale " << s;
  }
  // The images really are independent: changing one leaves the others' features.
  torch::NoGradGuard no_grad;
  torch::Tensor changed = images.clone();
  changed[1].fill_(0.5);
  const std::vector<torch::Tensor> other = fpn->forward(changed);
  EXPECT_TRUE(torch::allclose(other[2][0], single[2][0]));
  EXPECT_FALSE(torch::allclose(other[2][1], single[2][1]));
}

// Training (autograd on): the channels-last layers with the fused batch norm
// and ReLU give the outputs and parameter gradients of the same network in
// double (channels-last too, ATen's batch norm: the fused kernel is float
// only), the images' gradient too; the outputs stay channels-last.
TEST(FeatureNet, TrainingInChannelsLastEqualsDouble) {
  torch::manual_seed(2);
  FeatureNet fpn(FeatureNetOptions(8));
  const torch::Tensor images = torch::rand({2, 3, 32, 40});
  std::vector<torch::Tensor> outputs;
  auto forward = [&](const torch::Tensor& x) {
    outputs = fpn->forward(x);
    std::vector<torch::Tensor> flat;
    for (const torch::Tensor& f : outputs) flat.push_back(f.reshape({-1}));
    return torch::cat(flat);
  };
  const torch::Tensor grad = torch::randn({2 * (32 * 8 * 10 + 16 * 16 * 20 + 8 * 32 * 40)});
  auto run = [&](torch::ScalarType dtype) {
    return testing::OutputAndGradients(*fpn, dtype, images, grad, forward);
  };
  ASSERT_TRUE(BatchNormReLUFused(torch::rand({1, 8, 4, 4}).contiguous(torch::MemoryFormat::ChannelsLast),
                                 *fpn->named_modules()["conv0.0"]->as<ConvBnReLU2d>()->bn));
  const std::vector<torch::Tensor> got = run(torch::kFloat32);
  for (const torch::Tensor& f : outputs) EXPECT_TRUE(f.is_contiguous(torch::MemoryFormat::ChannelsLast));
  const std::vector<torch::Tensor> expected = run(torch::kFloat64);
  std::string why;
  EXPECT_TRUE(testing::GradientsAgree(got, expected, 1e-4, &why)) << why;
}

}  // namespace
}  // namespace wtmvs::model
