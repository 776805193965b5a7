// Cost Transformer (CT, paper Sec. 3.3): a window-based 3D transformer U-Net
// over the cost volume.
//   encoder: 2x4x4 patch embedding (G [+ extra] -> C'), then per level a 3D W-MSA and a
//            3D SW-MSA block and a spatial patch merging (C -> 2C);
//   decoder: per level a (1, 2, 2) deconvolution, concatenation with the
//            encoder skip and a linear fusion back to C;
//   head:    linear C' -> 2*4*4*G and patch expansion back to the volume's
//            shape, then a 1x1x1 convolution to one logit per hypothesis
//            (computed folded into one linear map, PatchExpansionLogits).
// Any D x H x W works: padding to patch multiples, window clipping and shift
// dropping on small axes, cropping back.
#pragma once

#include <torch/torch.h>

#include "model/window_attention.h"

namespace wtmvs::model {

struct CostTransformerOptions {
  CostTransformerOptions(int64_t in_channels, int64_t embed_dim) : in_channels_(in_channels), embed_dim_(embed_dim) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, embed_dim);
  // Channels after the G correlation groups that only the patch embedding
  // reads (the NCC channel); the head still expands to G.
  TORCH_ARG(int64_t, extra_channels) = 0;
  TORCH_ARG(Window3, window) = Window3{2, 8, 10};
  TORCH_ARG(int64_t, num_blocks) = 3;
  TORCH_ARG(int64_t, num_heads) = 2;
  TORCH_ARG(double, mlp_ratio) = 4.0;
  TORCH_ARG(int64_t, chunk) = 4;
};

// Shape: [B, G + extra, D, H, W] -> logits [B, D, H, W]
class CostTransformerImpl : public torch::nn::Module {
 public:
  explicit CostTransformerImpl(const CostTransformerOptions& options);
  void reset();
  torch::Tensor forward(const torch::Tensor& volume);

  CostTransformerOptions options;

 private:
  torch::nn::Conv3d patch_embed{nullptr}, prob{nullptr};
  torch::nn::LayerNorm embed_norm{nullptr};
  torch::nn::ModuleList blocks{nullptr}, merges{nullptr}, ups{nullptr}, fuses{nullptr};
  torch::nn::Linear expand{nullptr};
};
TORCH_MODULE(CostTransformer);

// The head's patch expansion and per-hypothesis logit in one: the logits
// prob(expand(x)) of the 2x4x4 voxels under each token, with `expand` a
// Linear C' -> 2*4*4*G (output index (patch voxel) * G + group) and `prob` a
// 1x1x1 Conv3d G -> 1, folded into one Linear C' -> 2*4*4 (exact up to
// rounding; differentiable in all four parameters).
// Shape: x [B, D', H', W', C'] -> [B, 2D', 4H', 4W']
torch::Tensor PatchExpansionLogits(const torch::Tensor& x, const torch::Tensor& expand_weight,
                                   const torch::Tensor& expand_bias, const torch::Tensor& prob_weight,
                                   const torch::Tensor& prob_bias, int64_t groups);

}  // namespace wtmvs::model
