// (Shifted-)window multi-head attention in 2D and 3D (Swin / Video Swin).
// 2D inputs are 3D inputs with D = 1 and a window depth of 1.
//
// Shape legend: B batch, D depth, H height, W width, C channels, N tokens per
// window (wd * wh * ww), nW windows per batch element, h heads.
#pragma once

#include <array>

#include <torch/torch.h>

namespace wtmvs::model {

using Window3 = std::array<int64_t, 3>;  // (d, h, w)

// [B, D, H, W, C] with D, H, W multiples of the window -> [B * nW, N, C].
torch::Tensor WindowPartition(const torch::Tensor& x, const Window3& window);
// Inverse of WindowPartition: [B * nW, N, C] -> [B, D, H, W, C].
torch::Tensor WindowReverse(const torch::Tensor& windows, const Window3& window, int64_t B,
                            int64_t D, int64_t H, int64_t W);

// [N, N] int64 index into a relative position bias table built for
// `table_window` ((2d-1)(2h-1)(2w-1) rows), for tokens of a (possibly smaller,
// clipped) `window`. Shared by every caller asking for the same pair: read only.
torch::Tensor RelativePositionIndex(const Window3& window, const Window3& table_window);

// [nW, N, N] additive mask (0 or -100) that keeps attention inside the
// regions of a cyclically shifted D x H x W volume.
torch::Tensor ShiftedWindowMask(int64_t D, int64_t H, int64_t W, const Window3& window,
                                const Window3& shift, const torch::TensorOptions& options);

// Clips the window to the input size and drops the shift on axes where the
// window covers the whole input (Video Swin's get_window_size).
void EffectiveWindow(const std::array<int64_t, 3>& size, const Window3& window, const Window3& shift,
                     Window3* eff_window, Window3* eff_shift);

// softmax(q k^T * scale + bias + mask) v.
//   q, k, v: [B_, h, N, d]; bias: [h, N, N] or undefined; mask: [nW, N, N]
//   or undefined (B_ must then be a multiple of nW, windows in partition
//   order). Unless SetFusedAttention(false): for float32 heads of 4, 8 or
//   16 channels on AVX2 + FMA the project's small-head kernel, with autograd
//   on or off (model/functional/small_head_attention.h); otherwise with
//   autograd off LibTorch >= 2's fused scaled_dot_product_attention. Else
//   the explicit product, with chunk > 0 and autograd off windows `chunk`
//   at a time in parallel so that the score tensor stays small.
torch::Tensor WindowAttentionCore(const torch::Tensor& q, const torch::Tensor& k,
                                  const torch::Tensor& v, const torch::Tensor& bias,
                                  const torch::Tensor& mask, int64_t chunk);

// Process-wide switch of the fused kernels above (default on; the bench and
// tests compare both).
void SetFusedAttention(bool enabled);

struct WindowAttentionOptions {
  WindowAttentionOptions(int64_t dim, int64_t num_heads, Window3 window)
      : dim_(dim), num_heads_(num_heads), window_(window) {}
  TORCH_ARG(int64_t, dim);
  TORCH_ARG(int64_t, num_heads);
  /// Window size the bias table is built for.
  TORCH_ARG(Window3, window);
  /// Windows per chunk at inference (0 = all at once).
  TORCH_ARG(int64_t, chunk) = 4;
};

// [B * nW * N] int32 rows of a [B, D, H, W] grid (D, H, W multiples of the
// window) for its windows after the cyclic shift by -shift:
// WindowPartition(roll(x, -shift)) row by row, as SmallHeadAttentionRows'
// token table (the same table scatters the outputs back, reversing both).
torch::Tensor WindowTokens(int64_t B, int64_t D, int64_t H, int64_t W, const Window3& window, const Window3& shift);

// Multi-head attention inside windows with a learned relative position bias.
// Self-attention, or cross-attention when `context` is given (queries from x,
// keys and values from context; same projections).
//   x, context: [B_, N, C] -> [B_, N, C]
// With `tokens` (WindowTokens; only where Covers): x is a grid's rows
// [T, C], each window's tokens gathered through the table by the small-head
// kernel, and the output the grid's rows [T, C].
class WindowAttentionImpl : public torch::nn::Module {
 public:
  explicit WindowAttentionImpl(const WindowAttentionOptions& options);
  void reset();
  void reset_parameters();
  // With `norm`, x is normalised by it first (in training on the
  // small-head path its output is recomputed in the backward pass, not kept).
  torch::Tensor forward(const torch::Tensor& x, const Window3& window, const torch::Tensor& mask = {},
                        const torch::Tensor& context = {}, const torch::Tensor& tokens = {},
                        torch::nn::LayerNormImpl* norm = nullptr);
  // Whether the small-head kernel takes windows of `window` for tensors of
  // these options (then `tokens` may be given).
  bool Covers(const Window3& window, const torch::TensorOptions& options) const;

  WindowAttentionOptions options;

 private:
  torch::nn::Linear qkv{nullptr}, proj{nullptr};
  torch::Tensor relative_position_bias_table;
};
TORCH_MODULE(WindowAttention);

struct SwinBlockOptions {
  SwinBlockOptions(int64_t dim, int64_t num_heads, Window3 window)
      : dim_(dim), num_heads_(num_heads), window_(window) {}
  TORCH_ARG(int64_t, dim);
  TORCH_ARG(int64_t, num_heads);
  TORCH_ARG(Window3, window);
  /// SW-MSA (cyclic shift by window / 2) instead of W-MSA.
  TORCH_ARG(bool, shifted) = false;
  TORCH_ARG(double, mlp_ratio) = 4.0;
  TORCH_ARG(int64_t, chunk) = 4;
};

// Pre-norm Swin block: x + (S)W-MSA(LN(x)), then x + MLP(LN(x)). Pads to
// window multiples, clips windows and drops shifts on small axes, crops back.
//   x: [B, D, H, W, C] -> [B, D, H, W, C]
class SwinBlockImpl : public torch::nn::Module {
 public:
  explicit SwinBlockImpl(const SwinBlockOptions& options);
  void reset();
  torch::Tensor forward(const torch::Tensor& x);

  SwinBlockOptions options;

 private:
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  WindowAttention attn{nullptr};
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(SwinBlock);

// The residual MLP of a transformer block (used by SwinBlock and the
// epipolar inter-attention): x + fc2(GELU(fc1(norm(x)))) per token.
// Without autograd the sum is written into `x` (a fresh tensor the caller
// hands over) a chunk of tokens at a time, so the 4C-wide hidden layer never
// exists for all tokens at once.  x: [..., C]
torch::Tensor AddMlp(torch::Tensor x, torch::nn::LayerNorm& norm, torch::nn::Linear& fc1, torch::nn::Linear& fc2);

// Spatial 2x2 patch merging (Video Swin): pads odd H, W, concatenates the 4
// neighbours, LN(4C), Linear 4C -> 2C.  [B, D, H, W, C] -> [B, D, H/2, W/2, 2C]
class PatchMergingImpl : public torch::nn::Module {
 public:
  explicit PatchMergingImpl(int64_t dim);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear reduction{nullptr};
};
TORCH_MODULE(PatchMerging);

// Normal(0, std) truncated to [-2 std, 2 std] (LibTorch 1.13 has no trunc_normal_).
void TruncNormal(torch::Tensor& t, double std);

}  // namespace wtmvs::model
