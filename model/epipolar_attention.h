// Window-based Epipolar Transformer (WET, paper Sec. 3.2): intra-attention
// (W-MSA then SW-MSA on every view) and window-based epipolar
// inter-attention (reference windows attend into windows placed around the
// warped reference window centres in each source; only sources updated).
//
// Choices the paper leaves open (docs/model.md): source windows are sampled
// bilinearly around the warped centre (zeros outside the image); queries come
// from the source, keys/values from the reference; the updated source window
// is written back to the pixels of the window around the rounded centre, and
// pixels covered by several windows get their average, pixels covered by none
// keep their features. The window centre's depth is the pass-A depth
// (bilinear at the centre).
#pragma once

#include <torch/torch.h>

#include "model/window_attention.h"

namespace wtmvs::model {

// Centres of the reference windows (window w x w over a map padded to window
// multiples) in pixel coordinates: [nh * nw, 2] (x, y), row-major.
torch::Tensor ReferenceWindowCentres(int64_t height, int64_t width, int64_t window,
                                     const torch::TensorOptions& options);

// Warps each reference window centre with its depth into the source view.
//   depth [B, H, W] (reference, at the feature resolution); returns [B, M, 2].
torch::Tensor EpipolarWindowCentres(const torch::Tensor& depth, const torch::Tensor& ref_proj,
                                    const torch::Tensor& src_proj, int64_t window);

struct EpipolarAttentionOptions {
  EpipolarAttentionOptions(int64_t dim, int64_t num_heads, int64_t window)
      : dim_(dim), num_heads_(num_heads), window_(window) {}
  TORCH_ARG(int64_t, dim);
  TORCH_ARG(int64_t, num_heads);
  TORCH_ARG(int64_t, window);
  TORCH_ARG(double, mlp_ratio) = 4.0;
  TORCH_ARG(int64_t, chunk) = 4;
};

// Shape:
//   ref, src: [B, C, H, W]; ref_proj, src_proj: [B, 4, 4] at this resolution;
//   depth: [B, H, W] reference depth -> updated src [B, C, H, W]
class EpipolarInterAttentionImpl : public torch::nn::Module {
 public:
  explicit EpipolarInterAttentionImpl(const EpipolarAttentionOptions& options);
  void reset();
  torch::Tensor forward(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& ref_proj,
                        const torch::Tensor& src_proj, const torch::Tensor& depth);

  EpipolarAttentionOptions options;

 private:
  torch::nn::LayerNorm norm_q{nullptr}, norm_kv{nullptr}, norm2{nullptr};
  WindowAttention attn{nullptr};
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(EpipolarInterAttention);

struct WetOptions {
  WetOptions(int64_t dim, int64_t num_heads, int64_t window)
      : dim_(dim), num_heads_(num_heads), window_(window) {}
  TORCH_ARG(int64_t, dim);
  TORCH_ARG(int64_t, num_heads);
  TORCH_ARG(int64_t, window);
  TORCH_ARG(int64_t, num_blocks) = 1;
  TORCH_ARG(double, mlp_ratio) = 4.0;
  TORCH_ARG(int64_t, chunk) = 4;
};

// N blocks of [intra W-MSA, intra SW-MSA on all views; inter-attention for
// every source].
//   features: [B, V, C, H, W] (view 0 = reference); projs: [B, V, 4, 4] at
//   this resolution; depth: [B, H, W] -> [B, V, C, H, W]
class WetImpl : public torch::nn::Module {
 public:
  explicit WetImpl(const WetOptions& options);
  void reset();
  torch::Tensor forward(const torch::Tensor& features, const torch::Tensor& projs, const torch::Tensor& depth);

  WetOptions options;

 private:
  torch::nn::ModuleList intra{nullptr}, inter{nullptr};
};
TORCH_MODULE(Wet);

}  // namespace wtmvs::model
