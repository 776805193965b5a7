// relu(bn(x)) for a batch norm in training mode on a channels-last input,
// as one kernel: the FPN's training pass (fpn.cc) runs its narrow (8 to 32
// channel) convolutions channels-last, where ATen's batch norm is slowest
// for 8 channels and batch norm, ReLU and their backwards are four passes of
// their own.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// relu(bn(x)) for x [N, C, H, W]. With bn in training mode (affine, running
// statistics, a momentum) and x channels-last contiguous float32 on a CPU
// with AVX2 + FMA, C a multiple of 8: the batch's mean and biased variance
// per channel in one pass (sums shifted by the first pixel, in double), the
// running statistics updated as BatchNorm2d does (unbiased variance,
// num_batches_tracked), then max(0, x scale + shift) in one pass; the
// backward is two passes over x and the gradient (the ReLU's mask
// recomputed from x). Returns a channels-last tensor. Anything else:
// torch::relu(bn(x)).
torch::Tensor BatchNormReLU(const torch::Tensor& x, torch::nn::BatchNorm2dImpl& bn);

// Whether BatchNormReLU takes its own kernel for x and bn.
bool BatchNormReLUFused(const torch::Tensor& x, const torch::nn::BatchNorm2dImpl& bn);

// Process-wide switch (default on), for benchmarks and tests.
void SetBatchNormReLUFused(bool enabled);

}  // namespace wtmvs::model
