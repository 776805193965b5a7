#include "model/image_tensor.h"

#include <cmath>
#include <cstring>

#include <torch/torch.h>

namespace wtmvs::model {

torch::Tensor ImageToTensor(const bridge::RgbImage& image) {
  return torch::from_blob(const_cast<float*>(image.data.data()), {3, image.height, image.width},
                          torch::kFloat32)
      .clone();
}

bridge::RgbImage TensorToImage(const torch::Tensor& tensor) {
  TORCH_CHECK(tensor.dim() == 3 && tensor.size(0) == 3, "expected [3, H, W], got ", tensor.sizes());
  const torch::Tensor t = tensor.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  bridge::RgbImage image;
  image.height = static_cast<int>(t.size(1));
  image.width = static_cast<int>(t.size(2));
  image.data.resize(t.numel());
  std::memcpy(image.data.data(), t.data_ptr<float>(), t.numel() * sizeof(float));
  return image;
}

torch::Tensor MapToTensor(const bridge::Mat& map) {
  TORCH_CHECK(map.channels == 1, "MapToTensor expects a 1-channel map");
  return torch::from_blob(const_cast<float*>(map.data.data()), {map.height, map.width}, torch::kFloat32).clone();
}

bridge::Mat TensorToMap(const torch::Tensor& tensor) {
  TORCH_CHECK(tensor.dim() == 2, "TensorToMap expects [H, W], got ", tensor.sizes());
  const torch::Tensor c = tensor.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  bridge::Mat map(static_cast<int>(c.size(1)), static_cast<int>(c.size(0)), 1);
  std::memcpy(map.data.data(), c.data_ptr<float>(), map.data.size() * sizeof(float));
  for (float& v : map.data) {
    if (!std::isfinite(v)) v = 0;
  }
  return map;
}

torch::Tensor IntrinsicsTensor(const bridge::MvsCamera& camera) {
  torch::Tensor K = torch::empty({3, 3}, torch::kFloat32);
  auto a = K.accessor<float, 2>();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) a[r][c] = static_cast<float>(camera.K(r, c));
  }
  return K;
}

torch::Tensor ExtrinsicsTensor(const bridge::MvsCamera& camera) {
  torch::Tensor E = torch::eye(4, torch::kFloat32);
  auto a = E.accessor<float, 2>();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) a[r][c] = static_cast<float>(camera.R(r, c));
    a[r][3] = static_cast<float>(camera.t(r));
  }
  return E;
}

}  // namespace wtmvs::model
