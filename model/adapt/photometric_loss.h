// Self-supervised losses for per-scene adaptation (no ground truth): the
// reference image against each source warped through the estimated depth,
// and an edge-aware depth smoothness term.
//
// Choices (docs/model.md "Per-scene adaptation"): the per-pixel error is
// Monodepth2's 0.85 (1 - SSIM) / 2 + 0.15 |I_ref - I_src->ref| on a 3x3
// window, averaged over the colour channels; each pixel takes its minimum over
// the sources whose projection lies inside the image (occlusions and the
// image border are seen by at least one of them), and pixels seen by none
// do not count. Smoothness is on depth divided by its mean, weighted by
// exp(-|image gradient|), so it does not depend on the scene's scale.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// SSIM of two [B, C, H, W] images over 3x3 windows (reflection padding):
// [B, C, H, W] in [-1, 1].
torch::Tensor Ssim(const torch::Tensor& x, const torch::Tensor& y);

struct PhotometricTerms {
  torch::Tensor loss;        // scalar: mean over pixels seen by a source
  torch::Tensor error;       // [B, H, W] the per-pixel minimum (0 where no source sees the pixel)
  torch::Tensor seen;        // [B, H, W] float, 1 where some source sees the pixel
};

// depth [B, H, W] of the reference; images [B, V, 3, H, W] with view 0 the
// reference; K [B, V, 3, 3] for this H x W; E [B, V, 4, 4] world to camera.
PhotometricTerms PhotometricLoss(const torch::Tensor& depth, const torch::Tensor& images, const torch::Tensor& K,
                                 const torch::Tensor& E);

// depth [B, H, W], image [B, 3, H, W] -> scalar.
torch::Tensor EdgeAwareSmoothness(const torch::Tensor& depth, const torch::Tensor& image);

}  // namespace wtmvs::model
