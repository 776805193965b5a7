// The 3D-CNN regularizer of CasMVSNet (CostRegNet, a 3D U-Net with three
// stride-2 levels and additive skips), the paper's ablation baseline for CT.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// Conv3d (no bias) + BatchNorm3d + ReLU, or the transposed convolution for
// deconv = true (stride 2, output padding 1). Submodules "conv" and "bn", as
// CasMVSNet's ConvBnReLU3D/Deconv3d, so that reference state dicts map 1:1.
struct ConvBnReLU3dImpl : torch::nn::Module {
  ConvBnReLU3dImpl(int64_t in, int64_t out, int64_t kernel, int64_t stride, bool deconv = false);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::AnyModule conv;
  torch::nn::BatchNorm3d bn{nullptr};
};
TORCH_MODULE(ConvBnReLU3d);

struct CostRegNetOptions {
  CostRegNetOptions(int64_t in_channels, int64_t base_channels)
      : in_channels_(in_channels), base_channels_(base_channels) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, base_channels);
};

// Shape: [B, G, D, H, W] -> logits [B, D, H, W] (padded to multiples of 8
// internally, cropped back).
class CostRegNetImpl : public torch::nn::Module {
 public:
  explicit CostRegNetImpl(const CostRegNetOptions& options);
  torch::Tensor forward(const torch::Tensor& volume);

  CostRegNetOptions options;

 private:
  ConvBnReLU3d conv0{nullptr}, conv1{nullptr}, conv2{nullptr}, conv3{nullptr}, conv4{nullptr}, conv5{nullptr},
      conv6{nullptr}, conv7{nullptr}, conv9{nullptr}, conv11{nullptr};
  torch::nn::Conv3d prob{nullptr};
};
TORCH_MODULE(CostRegNet);

}  // namespace wtmvs::model
