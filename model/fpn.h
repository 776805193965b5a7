// FPN feature extractor (CasMVSNet FeatureNet, "fpn" mode).
#pragma once

#include <vector>

#include <torch/torch.h>

namespace wtmvs::model {

// Conv2d (no bias) + BatchNorm2d + ReLU.
struct ConvBnReLU2dImpl : torch::nn::Module {
  ConvBnReLU2dImpl(int64_t in, int64_t out, int64_t kernel = 3, int64_t stride = 1);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(ConvBnReLU2d);

struct FeatureNetOptions {
  explicit FeatureNetOptions(int64_t base_channels = 8) : base_channels_(base_channels) {}
  /// Base channel count b; outputs have 4b, 2b and b channels.
  TORCH_ARG(int64_t, base_channels);
};

// Shape:
//   input:  [B, 3, H, W], H and W multiples of 4
//   output: {[B, 4b, H/4, W/4], [B, 2b, H/2, W/2], [B, b, H, W]}
// Under autograd (training) the layers run on channels-last tensors, where
// oneDNN's narrow convolutions need no reorders (forward and backward ~1.5x
// faster at 8 to 32 channels), their weight gradients from the project's
// kernel (ChannelsLastConv2d), batch norm and ReLU as one kernel
// (BatchNormReLU), and the outputs stay channels-last (the warp kernels and
// the WET read them as [B, H, W, C] rows: no copies). Without autograd
// the layout stays contiguous (the inference maps unchanged) and the images
// run one at a time (peak memory of one image).
class FeatureNetImpl : public torch::nn::Module {
 public:
  explicit FeatureNetImpl(const FeatureNetOptions& options = FeatureNetOptions());
  void reset();
  std::vector<torch::Tensor> forward(const torch::Tensor& images);

  FeatureNetOptions options;

 private:
  std::vector<torch::Tensor> ExtractFeatures(const torch::Tensor& images);

  torch::nn::Sequential conv0{nullptr}, conv1{nullptr}, conv2{nullptr};
  torch::nn::Conv2d out1{nullptr}, out2{nullptr}, out3{nullptr}, inner1{nullptr}, inner2{nullptr};
};
TORCH_MODULE(FeatureNet);

}  // namespace wtmvs::model
