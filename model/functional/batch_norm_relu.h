// relu(bn(x)) for a batch norm in training mode as one kernel: ATen's batch
// norm, ReLU and their backwards are four passes of their own, and its
// channels-last batch norm is slowest for 8 channels, which the FPN's
// training pass (fpn.cc) runs channels-last; PixelwiseNet's (cost_volume.cc)
// are channels-first over [48, 64, 80] voxels.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// relu(bn(x)) for x [N, C, H, W] or [N, C, D, H, W]. With bn in training
// mode (affine, running statistics, a momentum) and x float32 on a CPU with
// AVX2 + FMA, contiguous, or channels-last 4-D with C a multiple of 8 (at
// most 64): the batch's mean and biased variance per channel in one pass
// (sums shifted by the channel's first value, in double), the running
// statistics updated as BatchNorm's forward does (unbiased variance,
// num_batches_tracked), then max(0, x scale + shift) in one pass; the
// backward is two passes over x and the gradient (the ReLU's mask
// recomputed from x). Returns x's layout. Anything else: torch::relu(bn(x)).
torch::Tensor BatchNormReLU(const torch::Tensor& x, torch::nn::BatchNorm2dImpl& bn);
torch::Tensor BatchNormReLU(const torch::Tensor& x, torch::nn::BatchNorm3dImpl& bn);

// Whether BatchNormReLU takes its own kernel for x and bn.
bool BatchNormReLUFused(const torch::Tensor& x, const torch::nn::BatchNorm2dImpl& bn);
bool BatchNormReLUFused(const torch::Tensor& x, const torch::nn::BatchNorm3dImpl& bn);

// Process-wide switch (default on), for benchmarks and tests.
void SetBatchNormReLUFused(bool enabled);

}  // namespace wtmvs::model
