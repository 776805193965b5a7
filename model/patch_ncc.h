// Zero-mean normalised cross-correlation of image patches over the plane
// sweep: a matching cost computed on the grey images themselves, invariant to
// gain and offset, that the cost volume can carry beside the learned
// group-wise correlation (WtMvsNetOptions::ncc_window; not in the paper, see
// docs/model.md "NCC channel").
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// Grey image [N, 1, H, W] (channel mean) area-downsampled by `factor` (1, 2,
// 4: the stage resolutions) from images [N, 3, H * factor, W * factor].
torch::Tensor GreyAtScale(const torch::Tensor& images, int64_t factor);

// ref [B, 1, H, W], warped [B, 1, D, H, W] -> [B, 1, D, H, W] in [-1, 1]:
// per pixel and hypothesis the NCC of the window x window patches (box
// weights, clipped at the border). Patches with a standard deviation well
// below kNccMinStd score towards 0, not noise.
constexpr double kNccMinStd = 0.01;  // of the [0, 1] intensity
torch::Tensor PatchNcc(const torch::Tensor& ref, const torch::Tensor& warped, int64_t window);

}  // namespace wtmvs::model
