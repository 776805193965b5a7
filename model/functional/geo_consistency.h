// The geometric consistency loss (losses.h's GeoLoss) as one pass over the
// reference pixels on the CPU. Each pixel's term depends on its own depth
// only, so the pass carries, beside each term, its derivative by that
// depth (forward-mode differentiation through the projection, the bilinear
// sample of the source's ground truth, the back-projection, the errors and
// Phi): the backward is that derivative times the incoming gradient, where
// ATen's composition takes ~560 small operators a stage forward, and their
// backward.
#pragma once

#include <torch/torch.h>

#include "model/wtmvsnet_options.h"

namespace wtmvs::model {

// GeoLoss(depth, ...) with its arguments as there (depth [B, H, W], ref_proj
// [B, 4, 4], src_projs [B, S, 4, 4], src_gt and src_mask [B, S, H, W],
// ref_mask [B, H, W]), the pixel's arithmetic in double. Differentiable in
// depth only. Undefined (nothing computed) unless the tensors are on the CPU
// and in float32 or float64, and only depth may require a gradient; the
// caller then composes it from ATen's operators.
torch::Tensor FusedGeoLoss(const torch::Tensor& depth, const torch::Tensor& ref_proj, const torch::Tensor& src_projs,
                           const torch::Tensor& src_gt, const torch::Tensor& src_mask, const torch::Tensor& ref_mask,
                           double tau_pixels, double tau_depth, double gamma, GeoPixelSet pixel_set);

// Turns the fused pass on (default) or off process-wide (tests, ablations).
void SetFusedGeoLoss(bool enabled);

}  // namespace wtmvs::model
