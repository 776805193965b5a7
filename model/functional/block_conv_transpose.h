// A ConvTranspose3d whose kernel equals its stride (no padding, output
// padding or dilation, one group: the Cost Transformer's patch expanding,
// 2C -> C over 1 x 2 x 2 blocks): each input voxel writes its own block of
// kd x kh x kw output voxels, a per-voxel linear map, written as a matrix
// product in training on the CPU.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// conv(x) for channels-last x [B, D, H, W, Cin] -> channels-last [B, D kd,
// H kh, W kw, Cout]. In training (under autograd, or conv in training mode:
// training's pass A) on the CPU, as x's [B D H W, Cin] times the weight
// [Cin, kd kh kw Cout] (the bias repeated for each block voxel), then the
// blocks put in place (one copy; the backward is two more products): ATen's
// transposed convolution unfolds on one thread (vol2col) and needs the input
// channels-first. Inference (eval mode without autograd), other devices and
// any other transposed convolution take conv->forward on the permuted input
// (bitwise as before; its channels-last result is a permuted view).
torch::Tensor BlockConvTranspose3d(const torch::Tensor& x, torch::nn::ConvTranspose3dImpl& conv);

// Whether BlockConvTranspose3d takes the product for conv and x.
bool BlockConvTranspose3dAsProduct(const torch::Tensor& x, const torch::nn::ConvTranspose3dImpl& conv);

// Process-wide switch (default on), for benchmarks and tests.
void SetBlockConvTranspose3dAsProduct(bool enabled);

}  // namespace wtmvs::model
