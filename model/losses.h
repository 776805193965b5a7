// Losses (paper Sec. 3.4): cross entropy on the probability volume against
// the hypothesis nearest to the ground truth, and the geometric consistency
// loss (Geo) that reprojects the estimated depth through the ground-truth
// depth of each source view and back.
//
// Choices (docs/model.md): Geo is computed on the expectation depth (WTA has
// no gradient); Phi(x) = 2 sigmoid(x) - 1, which is 0 for a consistent pixel
// (the paper's plain sigmoid only adds a constant 0.5); the reprojected
// depth error uses the depth of the reprojected point, |z'' - D0(p)| / D0(p);
// source ground truth is sampled bilinearly and counts as valid where the
// bilinear mask is ~1.
#pragma once

#include <torch/torch.h>

#include "model/wtmvsnet.h"
#include "model/wtmvsnet_options.h"

namespace wtmvs::model {

// prob, hypotheses [B, D, H, W]; gt_depth, mask [B, H, W] -> scalar
// -sum(mask * log(p_target + 1e-6)) / sum(mask).
torch::Tensor CrossEntropyLoss(const torch::Tensor& prob, const torch::Tensor& hypotheses,
                               const torch::Tensor& gt_depth, const torch::Tensor& mask);

// depth [B, H, W] (estimate, reference), ref_proj [B, 4, 4], src_projs
// [B, S, 4, 4], src_gt [B, S, H, W], src_mask [B, S, H, W], ref_mask [B, H, W]
// -> scalar mean over the chosen pixel set and the sources.
torch::Tensor GeoLoss(const torch::Tensor& depth, const torch::Tensor& ref_proj, const torch::Tensor& src_projs,
                      const torch::Tensor& src_gt, const torch::Tensor& src_mask, const torch::Tensor& ref_mask,
                      double tau_pixels, double tau_depth, double gamma, GeoPixelSet pixel_set);

struct LossTerms {
  torch::Tensor total;
  std::vector<torch::Tensor> ce;   // per stage, unweighted
  std::vector<torch::Tensor> geo;  // per stage, unweighted (empty if geo_weight = 0)
};

// The total loss sum_s (lambda1 CE_s + lambda2 Geo_s).
//   gt_depth [B, V, H, W] for every view (0 where unknown), K [B, V, 3, 3],
//   E [B, V, 4, 4]; H and W multiples of 4 (the network input size).
LossTerms WtMvsNetLoss(const WtMvsNetOutput& output, const torch::Tensor& gt_depth, const torch::Tensor& K,
                       const torch::Tensor& E, const LossOptions& options);

}  // namespace wtmvs::model
