// Plane-sweep warping and group-wise correlation in one pass: the cost of
// one source view without the warped [B, C, D, H, W] source volume.
//
// On CPU, for float32 and C <= 64, a kernel projects each reference pixel,
// samples each source feature bilinearly at the projected point and
// correlates it with the reference in place (at::parallel_for over the D x H
// rows); under autograd (training) the same kernel runs forward and its own
// backward kernel gives the gradients of the reference and source features
// (the depth hypotheses must not need one). Otherwise (CUDA, other dtypes,
// depths with a gradient) it is HomographyWarp followed by
// GroupWiseCorrelation, the definition it is tested against.
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// ref [B, C, H, W], warped [B, C, D, H, W] -> [B, G, D, H, W]: the mean over
// each group of C / G channels of ref * warped.
torch::Tensor GroupWiseCorrelation(const torch::Tensor& ref, const torch::Tensor& warped, int64_t groups);

// ref [B, C, H, W], src [B, C, Hs, Ws], src_proj / ref_proj [B, 4, 4],
// depth [B, D, H, W] -> [B, G, D, H, W]: for each group the mean over its
// C / G channels of ref * (source sampled bilinearly, zeros outside).
// *valid, if given, receives [B, D, H, W] as HomographyWarp's.
torch::Tensor WarpedGroupCorrelation(const torch::Tensor& ref, const torch::Tensor& src,
                                     const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                                     const torch::Tensor& depth, int64_t groups, torch::Tensor* valid = nullptr);

// Whether WarpedGroupCorrelation takes the fused kernel without autograd
// for these inputs (inference).
bool UsesFusedWarpCorrelation(const torch::Tensor& ref, const torch::Tensor& src);

// Whether it takes the fused kernel and its backward (training: autograd on
// and ref or src needing a gradient, depth not).
bool UsesFusedWarpCorrelationBackward(const torch::Tensor& ref, const torch::Tensor& src,
                                      const torch::Tensor& depth);

// Process-wide switch (default on, both directions) so benchmarks and tests
// can time and compare the unfused path; not thread-safe to flip while the network runs.
void SetFusedWarpCorrelation(bool enabled);

// The cost volume's per-source step without the per-source volumes: with w =
// view_weight [B, 1, H, W] (undefined: 1) times the valid flag,
//   *numerator   [B, G, D, H, W] += w * WarpedGroupCorrelation(...)
//   *denominator [B, 1, D, H, W] += w
// (both created as zeros when undefined). Only where the fused kernel runs and
// autograd is off (inference); returns false, touching nothing, otherwise, and
// the caller takes the separate path.
bool AccumulateWarpedGroupCorrelation(const torch::Tensor& ref, const torch::Tensor& src,
                                      const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                                      const torch::Tensor& depth, int64_t groups, const torch::Tensor& view_weight,
                                      torch::Tensor* numerator, torch::Tensor* denominator);

// The cost volume's view-weighted mean over all sources in one call:
//   sum_i w_i WarpedGroupCorrelation(ref, srcs[i], ...) / (sum_i w_i + eps)
// -> [B, G, D, H, W], w_i = view_weights[i] [B, 1, H, W] (empty: 1) times
// source i's valid flag, by AccumulateWarpedGroupCorrelation (no per-source
// volume). Under autograd differentiable in ref, the sources and the view
// weights: the backward recomputes each source's samples in one pass over it
// instead of keeping its volume. Undefined (nothing computed) where the fused
// kernel does not run or the depths need a gradient; the caller then takes
// the separate path.
torch::Tensor WarpedCorrelationMean(const torch::Tensor& ref, const std::vector<torch::Tensor>& srcs,
                                    const std::vector<torch::Tensor>& src_projs, const torch::Tensor& ref_proj,
                                    const torch::Tensor& depth, int64_t groups,
                                    const std::vector<torch::Tensor>& view_weights, double eps);

// Process-wide switch (default on) for AccumulateWarpedGroupCorrelation and
// WarpedCorrelationMean, for the same benchmarks and tests.
void SetFusedViewAggregation(bool enabled);

// Process-wide switch (default on): the fused kernel takes eight pixels at a
// time on CPUs with AVX2 (detected at run time) for 8 groups of 8, 16 or 32
// channels (the paper preset), bitwise the same as the portable rows; off,
// the portable rows everywhere (for the same benchmarks and tests).
void SetVectorisedWarpCorrelation(bool enabled);

}  // namespace wtmvs::model
