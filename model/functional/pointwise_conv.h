// A Conv3d whose kernel is 1 (stride 1, built without padding: the callers'
// convolutions): a per-voxel linear map of the channels, written as a
// matrix product in training on the CPU.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// conv(x) for x [B, Cin, D, H, W] -> [B, Cout, D, H, W]. In training (under
// autograd, or conv in training mode: training's pass A) on the CPU, as
// weight [Cout, Cin] times x's [Cin, D*H*W] per batch item (the backward is
// two more products): oneDNN's convolution forward + backward was 2x slower
// at PixelwiseNet's shapes (8 -> 16 -> 8 -> 1 channels over [48, 64, 80]
// voxels: 46 -> 21 ms, docs/benchmarks.md). Inference (eval mode without
// autograd), other devices and any other convolution take conv->forward
// (bitwise as before).
torch::Tensor PointwiseConv3d(const torch::Tensor& x, torch::nn::Conv3dImpl& conv);

// Whether PointwiseConv3d takes the product for conv and x.
bool PointwiseConv3dAsProduct(const torch::Tensor& x, const torch::nn::Conv3dImpl& conv);

// Process-wide switch (default on), for benchmarks and tests.
void SetPointwiseConv3dAsProduct(bool enabled);

}  // namespace wtmvs::model
