// A Conv2d for training on channels-last CPU tensors whose backward takes the
// weight gradient from the project's kernel: oneDNN's weight gradient for the
// FPN's 8- to 32-channel layers (fpn.cc, channels-last in training) ran at a
// quarter to a half of its forward's speed, more than the forward and the
// input gradient together (docs/benchmarks.md).
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// conv(x) for x [B, Cin, H, W] -> [B, Cout, H', W']. Under autograd with the
// weight taking a gradient, x float32 and channels-last on a CPU with AVX2 +
// FMA, Cin and Cout multiples of 8, a square kernel, equal strides, equal
// explicit padding, dilation 1 and one group: the forward is ATen's
// convolution; in the backward ATen's convolution_backward gives the input's
// gradient alone, ConvWeightGradient the weight's and the output gradient's
// channel sums the bias's. Anything else: conv.forward(x), bitwise.
torch::Tensor ChannelsLastConv2d(const torch::Tensor& x, torch::nn::Conv2dImpl& conv);

// Whether ChannelsLastConv2d takes its own backward for x and conv.
bool ChannelsLastConv2dCovers(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv);

// The weight gradient [Cout, Cin, k, k] of a k x k convolution with `stride`
// and `padding` from its input x [B, Cin, H, W] and output gradient grad
// [B, Cout, H', W'], both float32 channels-last, Cin and Cout multiples of 8
// (checked; AVX2 + FMA): per output row, each tap's [Cout, Cin] sums over up
// to 64 pixels in registers (eight output channels by eight input channels),
// added into per-thread totals.
torch::Tensor ConvWeightGradient(const torch::Tensor& x, const torch::Tensor& grad, int64_t kernel, int64_t stride,
                                 int64_t padding);

// Process-wide switch (default on), for benchmarks and tests.
void SetChannelsLastConv2d(bool enabled);

}  // namespace wtmvs::model
