// Cost volume (paper Sec. 3.1): differentiable homography warping of the
// source features, group-wise correlation with the reference, and per-view
// pixel-wise visibility weights (PatchmatchNet/TransMVSNet PixelwiseNet),
// averaged over the sources. Projections behind a source camera or outside
// its image are masked out of the average. Optionally (ncc_window > 0) one
// more channel: the patch NCC of the grey images (model/patch_ncc.h), averaged
// with the same weights.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "model/functional/warped_correlation.h"
#include "model/regnet3d.h"

namespace wtmvs::model {

// Per-view visibility weight from a correlation volume:
//   [B, G, D, H, W] -> [B, 1, H, W] in (0, 1) (1x1x1 convs G -> 16 -> 8 -> 1,
//   sigmoid, max over D). Submodules named as TransMVSNet's PixelwiseNet.
class PixelwiseNetImpl : public torch::nn::Module {
 public:
  explicit PixelwiseNetImpl(int64_t groups);
  torch::Tensor forward(const torch::Tensor& correlation);

 private:
  ConvBnReLU3d conv0{nullptr}, conv1{nullptr};
  torch::nn::Conv3d conv2{nullptr};
};
TORCH_MODULE(PixelwiseNet);

struct CostVolumeOptions {
  explicit CostVolumeOptions(int64_t groups) : groups_(groups) {}
  TORCH_ARG(int64_t, groups);
  TORCH_ARG(bool, use_view_weights) = true;
  TORCH_ARG(int64_t, ncc_window) = 0;  // 0: no NCC channel
};

// Shape:
//   ref: [B, C, H, W]; srcs: V-1 x [B, C, H, W]; ref_proj: [B, 4, 4];
//   src_projs: V-1 x [B, 4, 4]; hypotheses: [B, D, H, W]
//   view_weights: V-1 x [B, 1, H, W], computed here when empty (stage 1) and
//   reused, upsampled, by later stages;
//   ref_grey [B, 1, H, W], src_greys V-1 x [B, 1, H, W]: the grey images at
//   this resolution, needed (only) when ncc_window > 0
//   -> [B, G, D, H, W], or [B, G + 1, D, H, W] with the NCC channel last
class CostVolumeImpl : public torch::nn::Module {
 public:
  explicit CostVolumeImpl(const CostVolumeOptions& options);
  torch::Tensor forward(const torch::Tensor& ref, const std::vector<torch::Tensor>& srcs,
                        const torch::Tensor& ref_proj, const std::vector<torch::Tensor>& src_projs,
                        const torch::Tensor& hypotheses, std::vector<torch::Tensor>* view_weights,
                        const torch::Tensor& ref_grey = {}, const std::vector<torch::Tensor>& src_greys = {});

  // G, plus 1 with the NCC channel.
  int64_t OutputChannels() const { return options.groups() + (options.ncc_window() > 0 ? 1 : 0); }

  CostVolumeOptions options;

 private:
  PixelwiseNet pixelwise{nullptr};
};
TORCH_MODULE(CostVolume);

}  // namespace wtmvs::model
