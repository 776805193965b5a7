#include "model/image_tensor.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace wtmvs::model {
namespace {

TEST(ImageTensor, PlanarLayoutRoundTrip) {
  bridge::RgbImage image;
  image.width = 5;
  image.height = 3;
  for (int i = 0; i < 45; ++i) image.data.push_back(i / 45.f);
  const torch::Tensor t = ImageToTensor(image);
  EXPECT_EQ(t.sizes(), torch::IntArrayRef({3, 3, 5}));
  EXPECT_FLOAT_EQ(t[1][2][4].item<float>(), (15 + 2 * 5 + 4) / 45.f);  // [C, H, W]
  image.data[0] = 7;  // the tensor owns a copy
  EXPECT_FLOAT_EQ(t[0][0][0].item<float>(), 0.f);
  EXPECT_EQ(TensorToImage(t * 2).data[44], 2 * 44 / 45.f);
  EXPECT_THROW(TensorToImage(torch::zeros({2, 3, 5})), c10::Error);
}

TEST(ImageTensor, CameraMatrices) {
  bridge::MvsCamera camera;
  camera.K << 100, 0, 32, 0, 110, 24, 0, 0, 1;
  camera.t = Eigen::Vector3d(1, 2, 3);
  const torch::Tensor K = IntrinsicsTensor(camera), E = ExtrinsicsTensor(camera);
  EXPECT_FLOAT_EQ(K[1][1].item<float>(), 110);
  EXPECT_FLOAT_EQ(K[0][2].item<float>(), 32);
  EXPECT_FLOAT_EQ(E[2][3].item<float>(), 3);
  EXPECT_FLOAT_EQ(E[3][3].item<float>(), 1);
}

}  // namespace
}  // namespace wtmvs::model
