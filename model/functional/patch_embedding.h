// The Cost Transformer's patch embedding in training: a Conv3d whose kernel
// equals its stride (non-overlapping patches) as matrix products over the
// unfolded patches, one row of patches (b, d', h') at a time in a thread's
// buffer, straight to channels-last tokens, with its own backward.
// oneDNN's backward of this convolution ran at ~18 GFLOP/s and handed the
// cost volume's gradient over channels-last; here both gradients are two
// matrix products and a fold (a permutation copy: every voxel belongs to one
// patch), and the volume's gradient comes back contiguous.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// x [B, C, D, H, W] (D, H, W multiples of the kernel), weight [E, C, kd, kh,
// kw], bias [E] -> tokens [B, D / kd, H / kh, W / kw, E], the same as
// conv3d(x, weight, bias, stride = kernel).permute(0, 2, 3, 4, 1). Undefined
// (nothing computed) unless autograd is on, x is float32 on the CPU and its
// sizes are multiples of the kernel: the caller then takes the convolution.
// The patches are unfolded again in the backward rather than kept.
torch::Tensor PatchEmbedding3d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias);

// Process-wide switch (default on), for benchmarks and tests.
void SetPatchEmbedding3d(bool enabled);

}  // namespace wtmvs::model
