#include "model/window_attention.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>

#include <ATen/Parallel.h>
#include <torch/version.h>

#include "model/functional/gelu.h"
#include "model/functional/gemm.h"
#include "model/functional/matmul_precision.h"
#include "model/functional/small_head_attention.h"
#include "model/functional/views.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;
using torch::indexing::None;
using torch::indexing::Slice;

torch::Tensor WindowPartition(const torch::Tensor& x, const Window3& win) {
  const int64_t B = x.size(0), D = x.size(1), H = x.size(2), W = x.size(3), C = x.size(4);
  TORCH_CHECK(D % win[0] == 0 && H % win[1] == 0 && W % win[2] == 0, "WindowPartition: ", x.sizes(),
              " is not a multiple of the window");
  // [B, D/wd, wd, H/wh, wh, W/ww, ww, C] -> [B, D/wd, H/wh, W/ww, wd, wh, ww, C]
  return x.view({B, D / win[0], win[0], H / win[1], win[1], W / win[2], win[2], C})
      .permute({0, 1, 3, 5, 2, 4, 6, 7})
      .reshape({-1, win[0] * win[1] * win[2], C});
}

torch::Tensor WindowReverse(const torch::Tensor& windows, const Window3& win, int64_t B, int64_t D,
                            int64_t H, int64_t W) {
  const int64_t C = windows.size(-1);
  return windows.view({B, D / win[0], H / win[1], W / win[2], win[0], win[1], win[2], C})
      .permute({0, 1, 4, 2, 5, 3, 6, 7})
      .reshape({B, D, H, W, C});
}

torch::Tensor WindowTokens(int64_t B, int64_t D, int64_t H, int64_t W, const Window3& win, const Window3& shift) {
  TORCH_CHECK(D % win[0] == 0 && H % win[1] == 0 && W % win[2] == 0, "WindowTokens: ", D, "x", H, "x", W,
              " is not a multiple of the window");
  TORCH_CHECK(B * D * H * W <= std::numeric_limits<int32_t>::max(), "WindowTokens: too many tokens for int32");
  torch::Tensor tokens = torch::empty({B * D * H * W}, torch::kInt32);
  int32_t* t = tokens.data_ptr<int32_t>();
  // Window (wd, wh, ww) of batch element b, token (i, j, l): rolled position
  // (wd win0 + i, ...), i.e. grid position (wd win0 + i + shift0) mod D, ...
  for (int64_t b = 0; b < B; ++b)
    for (int64_t wd = 0; wd < D / win[0]; ++wd)
      for (int64_t wh = 0; wh < H / win[1]; ++wh)
        for (int64_t ww = 0; ww < W / win[2]; ++ww)
          for (int64_t i = 0; i < win[0]; ++i)
            for (int64_t j = 0; j < win[1]; ++j)
              for (int64_t l = 0; l < win[2]; ++l) {
                const int64_t d = (wd * win[0] + i + shift[0]) % D, y = (wh * win[1] + j + shift[1]) % H,
                              x = (ww * win[2] + l + shift[2]) % W;
                *t++ = static_cast<int32_t>(((b * D + d) * H + y) * W + x);
              }
  return tokens;
}

namespace {

torch::Tensor ComputeRelativePositionIndex(const Window3& win, const Window3& table) {
  const int64_t N = win[0] * win[1] * win[2];
  torch::Tensor index = torch::empty({N, N}, torch::kInt64);
  int64_t* a = index.data_ptr<int64_t>();
  for (int64_t i = 0; i < N; ++i) {
    const int64_t di = i / (win[1] * win[2]), hi = (i / win[2]) % win[1], wi = i % win[2];
    for (int64_t j = 0; j < N; ++j) {
      const int64_t dj = j / (win[1] * win[2]), hj = (j / win[2]) % win[1], wj = j % win[2];
      a[i * N + j] = (di - dj + table[0] - 1) * (2 * table[1] - 1) * (2 * table[2] - 1) +
                     (hi - hj + table[1] - 1) * (2 * table[2] - 1) + (wi - wj + table[2] - 1);
    }
  }
  return index;
}

}  // namespace

torch::Tensor RelativePositionIndex(const Window3& win, const Window3& table) {
  // Each attention's forward asks for it (a few distinct windows a network):
  // computed once per (window, table) and shared, never written after.
  static std::mutex mutex;
  static std::map<std::array<int64_t, 6>, torch::Tensor> cache;
  const std::array<int64_t, 6> key = {win[0], win[1], win[2], table[0], table[1], table[2]};
  const std::lock_guard<std::mutex> lock(mutex);
  torch::Tensor& index = cache[key];
  if (!index.defined()) index = ComputeRelativePositionIndex(win, table);
  return index;
}

torch::Tensor ShiftedWindowMask(int64_t D, int64_t H, int64_t W, const Window3& win, const Window3& shift,
                                const torch::TensorOptions& options) {
  torch::Tensor labels = torch::zeros({1, D, H, W, 1}, torch::kFloat32);
  const int64_t sizes[3] = {D, H, W};
  // Region boundaries per axis: [0, S-win), [S-win, S-shift), [S-shift, S).
  auto ranges = [&](int axis) {
    std::vector<std::pair<int64_t, int64_t>> r;
    if (shift[axis] == 0) {
      r.emplace_back(0, sizes[axis]);
    } else {
      r.emplace_back(0, sizes[axis] - win[axis]);
      r.emplace_back(sizes[axis] - win[axis], sizes[axis] - shift[axis]);
      r.emplace_back(sizes[axis] - shift[axis], sizes[axis]);
    }
    return r;
  };
  float count = 0;
  for (const auto& [d0, d1] : ranges(0)) {
    for (const auto& [h0, h1] : ranges(1)) {
      for (const auto& [w0, w1] : ranges(2)) {
        labels.index_put_({Slice(), Slice(d0, d1), Slice(h0, h1), Slice(w0, w1), Slice()}, count);
        count += 1;
      }
    }
  }
  const torch::Tensor windows = WindowPartition(labels, win).squeeze(-1).contiguous();  // [nW, N]
  // -100 between tokens of different regions: [nW, N, N], one pass writing
  // it (zeros, a comparison and a masked fill were three passes).
  const int64_t nW = windows.size(0), N = windows.size(1);
  torch::Tensor mask = torch::empty({nW, N, N}, torch::kFloat32);
  const float* region = windows.data_ptr<float>();
  float* m = mask.data_ptr<float>();
  at::parallel_for(0, nW * N, 256, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const float* w = region + (row / N) * N;
      const float own = region[row];
      float* out = m + row * N;
      for (int64_t j = 0; j < N; ++j) out[j] = w[j] == own ? 0.f : -100.f;
    }
  });
  return mask.to(options);
}

void EffectiveWindow(const std::array<int64_t, 3>& size, const Window3& window, const Window3& shift,
                     Window3* eff_window, Window3* eff_shift) {
  for (int i = 0; i < 3; ++i) {
    if (size[i] <= window[i]) {
      (*eff_window)[i] = size[i];
      (*eff_shift)[i] = 0;
    } else {
      (*eff_window)[i] = window[i];
      (*eff_shift)[i] = shift[i];
    }
  }
}

namespace {

// softmax(q k^T * scale + bias + mask) v for q, k, v [B_, h, N, d], bias
// [h, N, N], mask [nW, N, N] (window b gets mask[b % nW]); either may be
// undefined.
torch::Tensor AttendOnce(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                         const torch::Tensor& bias, const torch::Tensor& mask) {
  const double scale = 1.0 / std::sqrt(static_cast<double>(q.size(-1)));
  torch::Tensor attn = PrecisionMatmul(q * scale, k.transpose(-2, -1));  // [B_, h, N, N], a fresh tensor
  // In place (the matmul's backward needs its inputs, not its output).
  if (bias.defined()) attn.add_(bias.unsqueeze(0));
  if (mask.defined()) {
    attn.view({-1, mask.size(0), attn.size(1), attn.size(2), attn.size(3)}).add_(mask.unsqueeze(1).unsqueeze(0));
  }
  return PrecisionMatmul(torch::softmax(attn, -1), v);  // [B_, h, N, d]
}

std::atomic<bool> g_fused_attention{true};

// LibTorch >= 2: at::scaled_dot_product_attention, a fused kernel that never
// holds the whole [B_, h, N, N] score tensor. Without a mask the bias
// broadcasts over the windows; with one, windows go in groups of g per call,
// folded into the head axis ([B, g * h, N, d]) with their bias + mask term
// ([1, g * h, N, N], ~8 MB). Undefined where unavailable (LibTorch 1.x).
torch::Tensor FusedAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                             const torch::Tensor& bias, const torch::Tensor& mask) {
#if TORCH_VERSION_MAJOR >= 2
  const int64_t B_ = q.size(0), h = q.size(1), N = q.size(2), d = q.size(3);
  const double scale = 1.0 / std::sqrt(static_cast<double>(d));
  const bool bf16 = MultipliesInBFloat16(q);
  const auto low = [&](const torch::Tensor& t) { return bf16 ? t.to(torch::kBFloat16) : t; };
  const auto attend = [&](const torch::Tensor& qq, const torch::Tensor& kk, const torch::Tensor& vv,
                          const torch::Tensor& term) {
    std::optional<torch::Tensor> m;
    if (term.defined()) m = low(term);
    return at::scaled_dot_product_attention(low(qq), low(kk), low(vv), m, 0.0, false, scale).to(q.scalar_type());
  };
  if (!mask.defined()) return attend(q, k, v, bias.defined() ? bias.unsqueeze(0) : bias);
  const int64_t nW = mask.size(0), B = B_ / nW;
  const int64_t g = std::clamp<int64_t>((int64_t{2} << 20) / (h * N * N), 1, nW);
  const auto windows = [&](const torch::Tensor& t, int64_t s, int64_t e) {
    return t.view({B, nW, h, N, d}).slice(1, s, e).reshape({B, (e - s) * h, N, d});
  };
  torch::Tensor out = torch::empty({B, nW, h, N, d}, q.options());
  for (int64_t s = 0; s < nW; s += g) {
    const int64_t e = std::min(nW, s + g);
    torch::Tensor term = mask.slice(0, s, e).unsqueeze(1);  // [e - s, 1, N, N]
    term = (bias.defined() ? term + bias.unsqueeze(0) : term.expand({e - s, h, N, N})).reshape({1, (e - s) * h, N, N});
    out.slice(1, s, e).copy_(attend(windows(q, s, e), windows(k, s, e), windows(v, s, e), term).view({B, e - s, h, N, d}));
  }
  return out.view({B_, h, N, d});
#else
  (void)q, (void)k, (void)v, (void)bias, (void)mask;
  return torch::Tensor();
#endif
}

}  // namespace

void SetFusedAttention(bool enabled) { g_fused_attention.store(enabled); }

torch::Tensor WindowAttentionCore(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                  const torch::Tensor& bias, const torch::Tensor& mask, int64_t chunk) {
  const int64_t num = q.size(0);
  if (g_fused_attention.load(std::memory_order_relaxed)) {
    // The small-head kernel at inference and in training (its own backward);
    // the flash kernel at inference only.
    if (!MultipliesInBFloat16(q)) {
      if (const torch::Tensor out = SmallHeadAttention(q, k, v, bias, mask); out.defined()) return out;
    }
    if (!torch::GradMode::is_enabled()) {
      if (const torch::Tensor out = FusedAttention(q, k, v, bias, mask); out.defined()) return out;
    }
  }
  if (torch::GradMode::is_enabled() || chunk <= 0 || chunk >= num || !q.device().is_cpu()) {
    return AttendOnce(q, k, v, bias, mask);
  }
  const int64_t nW = mask.defined() ? mask.size(0) : 1;
  // Chunks must not straddle a mask period: use a chunk size dividing nW.
  int64_t c = std::min(chunk, nW > 1 ? nW : chunk);
  while (mask.defined() && nW % c != 0) --c;
  torch::Tensor out = torch::empty_like(q);
  at::parallel_for(0, (num + c - 1) / c, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const int64_t s = i * c, e = std::min(num, s + c);
      const torch::Tensor m = mask.defined() ? mask.slice(0, s % nW, s % nW + (e - s)) : torch::Tensor();
      out.slice(0, s, e).copy_(AttendOnce(q.slice(0, s, e), k.slice(0, s, e), v.slice(0, s, e), bias, m));
    }
  });
  return out;
}

void TruncNormal(torch::Tensor& t, double std) {
  torch::NoGradGuard no_grad;
  t.normal_(0, std).clamp_(-2 * std, 2 * std);
}

namespace {

// fc(LayerNorm(x)) under autograd keeping x and the norm's statistics only:
// the backward recomputes the normalised x for fc's weight gradient, so that
// [tokens, C] activation is not held from the forward pass to the backward
// (float32 CPU, an affine norm and a biased fc: NormLinear checks).
class NormLinearFunction : public torch::autograd::Function<NormLinearFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& norm_weight, const torch::Tensor& norm_bias,
                               const torch::Tensor& weight, const torch::Tensor& bias, double eps) {
    const auto [y, mean, rstd] = at::native_layer_norm(x, {x.size(-1)}, norm_weight, norm_bias, eps);
    ctx->save_for_backward({x, norm_weight, norm_bias, weight, mean, rstd});
    ctx->saved_data["eps"] = eps;
    return GemmLinear(y, weight, bias);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list s = ctx->get_saved_variables();
    const torch::Tensor &x = s[0], &norm_weight = s[1], &norm_bias = s[2], &weight = s[3], &mean = s[4],
                        &rstd = s[5];
    const int64_t C = x.size(-1);
    // The normalised x again, as the forward pass computed it.
    const torch::Tensor y =
        std::get<0>(at::native_layer_norm(x, {C}, norm_weight, norm_bias, ctx->saved_data["eps"].toDouble()));
    const torch::Tensor grad = grads[0].reshape({-1, weight.size(0)});  // [T, N]
    const torch::Tensor grad_y = Gemm(grad, weight).view(x.sizes());    // [..., C]
    const auto [grad_x, grad_norm_weight, grad_norm_bias] =
        at::native_layer_norm_backward(grad_y, x, {C}, mean, rstd, norm_weight, norm_bias, {true, true, true});
    return {grad_x, grad_norm_weight, grad_norm_bias, Gemm(grad.t(), y.reshape({-1, C})), grad.sum(0),
            torch::Tensor()};
  }
};

// fc(norm(x)) (linear weight, bias): through NormLinearFunction under
// autograd where it applies, else the modules' path (PrecisionLinear).
torch::Tensor NormLinear(const torch::Tensor& x, torch::nn::LayerNormImpl& norm, const torch::Tensor& weight,
                         const torch::Tensor& bias) {
  const bool recompute = torch::GradMode::is_enabled() && x.device().is_cpu() && !MultipliesInBFloat16(x) &&
                         x.scalar_type() == torch::kFloat32 && norm.weight.defined() && norm.bias.defined() &&
                         bias.defined();
  if (!recompute) return PrecisionLinear(norm.forward(x), weight, bias);
  return NormLinearFunction::apply(x, norm.weight, norm.bias, weight, bias, norm.options.eps());
}

}  // namespace

// ---- WindowAttention ---------------------------------------------------------

WindowAttentionImpl::WindowAttentionImpl(const WindowAttentionOptions& options_) : options(options_) {
  reset();
}

void WindowAttentionImpl::reset() {
  const int64_t C = options.dim();
  TORCH_CHECK(C % options.num_heads() == 0, "WindowAttention: heads must divide dim");
  const Window3& w = options.window();
  qkv = register_module("qkv", torch::nn::Linear(C, 3 * C));
  proj = register_module("proj", torch::nn::Linear(C, C));
  relative_position_bias_table = register_parameter(
      "relative_position_bias_table",
      torch::zeros({(2 * w[0] - 1) * (2 * w[1] - 1) * (2 * w[2] - 1), options.num_heads()}));
  reset_parameters();
}

void WindowAttentionImpl::reset_parameters() { TruncNormal(relative_position_bias_table, 0.02); }

bool WindowAttentionImpl::Covers(const Window3& window, const torch::TensorOptions& options) const {
  // The kernel is float32: bfloat16 products keep the partition path.
  return g_fused_attention.load(std::memory_order_relaxed) && GetMatmulPrecision() != MatmulPrecision::kBFloat16 &&
         SmallHeadAttentionCovers(this->options.num_heads(), this->options.dim(), window[0] * window[1] * window[2],
                                  options);
}

torch::Tensor WindowAttentionImpl::forward(const torch::Tensor& input, const Window3& window, const torch::Tensor& mask,
                                           const torch::Tensor& context, const torch::Tensor& tokens,
                                           torch::nn::LayerNormImpl* norm) {
  const int64_t N = window[0] * window[1] * window[2], C = options.dim(), h = options.num_heads();
  TORCH_CHECK(tokens.defined() || (input.dim() == 3 && input.size(1) == N), "WindowAttention: ", input.sizes(),
              " is not windows of ", N, " tokens");
  // [h, N, N] bias gathered for the (possibly clipped) window, contiguous
  // (the table transposed first: its gather's backward then sums whole
  // rows, ~2x faster than through the [N, N, h] permutation).
  const torch::Tensor index = RelativePositionIndex(window, options.window()).to(input.device());
  const torch::Tensor bias =
      relative_position_bias_table.t().contiguous().index_select(1, index.view(-1)).view({h, N, N});
  const torch::Tensor& Wt = qkv->weight;
  const torch::Tensor& b = qkv->bias;
  if (Covers(window, input.options())) {
    // The small-head kernel on the projections' packed rows: no per-head,
    // per-window or per-slice copies either way.
    const torch::Tensor rows = input.reshape({-1, C});
    torch::Tensor out;
    if (context.defined()) {
      const torch::Tensor q = PrecisionLinear(norm ? norm->forward(rows) : rows, Wt.slice(0, 0, C), b.slice(0, 0, C));
      const torch::Tensor kv = PrecisionLinear(context.reshape({-1, C}), Wt.slice(0, C, 3 * C), b.slice(0, C, 3 * C));
      out = SmallHeadAttentionRows(q, kv, h, N, tokens, bias, mask);
    } else {
      const torch::Tensor projected = norm ? NormLinear(rows, *norm, Wt, b) : PrecisionLinear(rows, qkv);  // [T, 3C]
      out = SmallHeadAttentionRows(projected, {}, h, N, tokens, bias, mask);  // [T, C]
    }
    if (out.defined()) return PrecisionLinear(out, proj).view(input.sizes());
  }
  TORCH_CHECK(!tokens.defined(), "WindowAttention: a token table needs the small-head kernel (Covers)");
  const torch::Tensor x = norm ? norm->forward(input) : input;
  const int64_t B_ = x.size(0);
  torch::Tensor q, k, v;
  if (context.defined()) {
    q = PrecisionLinear(x, Wt.slice(0, 0, C), b.slice(0, 0, C));
    const torch::Tensor kv = PrecisionLinear(context, Wt.slice(0, C, 3 * C), b.slice(0, C, 3 * C));
    k = kv.slice(-1, 0, C);
    v = kv.slice(-1, C, 2 * C);
  } else {
    const torch::Tensor all = PrecisionLinear(x, qkv);  // [B_, N, 3C]
    q = all.slice(-1, 0, C);
    k = all.slice(-1, C, 2 * C);
    v = all.slice(-1, 2 * C, 3 * C);
  }
  auto heads = [&](const torch::Tensor& t) { return t.reshape({B_, N, h, C / h}).permute({0, 2, 1, 3}); };
  const torch::Tensor out =
      WindowAttentionCore(heads(q), heads(k), heads(v), bias, mask, options.chunk());  // [B_, h, N, d]
  return PrecisionLinear(out.permute({0, 2, 1, 3}).reshape({B_, N, C}), proj);
}

// ---- SwinBlock ---------------------------------------------------------------

namespace {

// fc2(GELU(h)) under autograd keeping only h: the backward recomputes
// GELU(h) for fc2's weight gradient, so the [tokens, 4C] activation is not
// held from the forward pass to the backward (float32; bfloat16 products
// take PrecisionLinear's path).
class GeluLinearFunction : public torch::autograd::Function<GeluLinearFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& h,
                               const torch::Tensor& weight, const torch::Tensor& bias) {
    ctx->save_for_backward({h, weight});
    std::vector<int64_t> sizes = h.sizes().vec();  // [..., 4C] -> [..., C]
    sizes.back() = weight.size(0);
    return Gemm(Gelu(h).view({-1, h.size(-1)}), weight.t(), bias).view(sizes);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list s = ctx->get_saved_variables();
    const torch::Tensor h = s[0].view({-1, s[0].size(-1)}), &weight = s[1];
    const torch::Tensor grad = grads[0].reshape({-1, weight.size(0)});  // [T, C]
    torch::Tensor grad_h = Gemm(grad, weight);                          // of GELU(h), then of h
    const torch::Tensor gelu = GeluWithBackward(h, grad_h);
    return {grad_h.view(s[0].sizes()), Gemm(grad.t(), gelu), grad.sum(0)};
  }
};

}  // namespace

torch::Tensor AddMlp(torch::Tensor x, torch::nn::LayerNorm& norm, torch::nn::Linear& fc1, torch::nn::Linear& fc2) {
  auto mlp = [&](const torch::Tensor& t) { return PrecisionLinear(F::gelu(PrecisionLinear(norm(t), fc1)), fc2); };
  if (torch::GradMode::is_enabled()) {
    if (MultipliesInBFloat16(x) || !x.device().is_cpu() || !fc2->bias.defined()) return x + mlp(x);
    const torch::Tensor h = NormLinear(x, *norm, fc1->weight, fc1->bias);  // [..., 4C]
    return x + GeluLinearFunction::apply(h.contiguous(), fc2->weight, fc2->bias);
  }
  const int64_t C = x.size(-1);
  if (!x.is_contiguous()) x = x.contiguous();
  const torch::Tensor tokens = x.view({-1, C});
  // ~8 MB of hidden activations a chunk.
  const int64_t rows = std::max<int64_t>(1024, (int64_t{2} << 20) / fc1->weight.size(0));
  for (int64_t r = 0; r < tokens.size(0); r += rows) {
    torch::Tensor part = tokens.slice(0, r, std::min(tokens.size(0), r + rows));
    part.add_(mlp(part));
  }
  return x;
}

SwinBlockImpl::SwinBlockImpl(const SwinBlockOptions& options_) : options(options_) { reset(); }

void SwinBlockImpl::reset() {
  const int64_t C = options.dim();
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({C})));
  attn = register_module("attn", WindowAttention(WindowAttentionOptions(C, options.num_heads(), options.window())
                                                      .chunk(options.chunk())));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({C})));
  const int64_t hidden = static_cast<int64_t>(C * options.mlp_ratio());
  fc1 = register_module("fc1", torch::nn::Linear(C, hidden));
  fc2 = register_module("fc2", torch::nn::Linear(hidden, C));
}

torch::Tensor SwinBlockImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 5, "SwinBlock expects [B, D, H, W, C], got ", x.sizes());
  const int64_t B = x.size(0), D = x.size(1), H = x.size(2), W = x.size(3);
  const Window3& w = options.window();
  const Window3 shift = options.shifted() ? Window3{w[0] / 2, w[1] / 2, w[2] / 2} : Window3{0, 0, 0};
  Window3 win, sh;
  EffectiveWindow({D, H, W}, w, shift, &win, &sh);
  const int64_t pd = (win[0] - D % win[0]) % win[0], ph = (win[1] - H % win[1]) % win[1],
                pw = (win[2] - W % win[2]) % win[2];
  const bool shifted = sh[0] || sh[1] || sh[2];
  if (pd + ph + pw == 0 && attn->Covers(win, x.options())) {
    // The kernel gathers the (shifted) windows from the grid's rows and
    // writes its output back to them: no roll, partition or reverse copies;
    // norm1 goes with the qkv projection (not kept for the backward pass).
    const torch::Tensor mask = shifted ? ShiftedWindowMask(D, H, W, win, sh, x.options()) : torch::Tensor();
    const torch::Tensor y =
        attn->forward(x.reshape({-1, x.size(4)}), win, mask, {}, WindowTokens(B, D, H, W, win, sh), norm1.get());
    return AddMlp(x + y.view(x.sizes()), norm2, fc1, fc2);
  }
  torch::Tensor y = norm1(x);
  if (pd || ph || pw) y = F::pad(y, F::PadFuncOptions({0, 0, 0, pw, 0, ph, 0, pd}));
  const int64_t Dp = D + pd, Hp = H + ph, Wp = W + pw;
  torch::Tensor mask;
  if (shifted) {
    y = torch::roll(y, {-sh[0], -sh[1], -sh[2]}, {1, 2, 3});
    mask = ShiftedWindowMask(Dp, Hp, Wp, win, sh, y.options());
  }
  torch::Tensor windows = attn->forward(WindowPartition(y, win), win, mask);  // [B*nW, N, C]
  y = WindowReverse(windows, win, B, Dp, Hp, Wp);
  if (shifted) y = torch::roll(y, {sh[0], sh[1], sh[2]}, {1, 2, 3});
  y = Crop(y, 1, {D, H, W});
  return AddMlp(x + y, norm2, fc1, fc2);
}

// ---- PatchMerging -------------------------------------------------------------

PatchMergingImpl::PatchMergingImpl(int64_t dim) {
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({4 * dim})));
  reduction = register_module("reduction", torch::nn::Linear(torch::nn::LinearOptions(4 * dim, 2 * dim).bias(false)));
}

torch::Tensor PatchMergingImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = x;
  const int64_t H = x.size(2), W = x.size(3);
  if (H % 2 || W % 2) y = F::pad(y, F::PadFuncOptions({0, 0, 0, W % 2, 0, H % 2}));
  const torch::Tensor x0 = y.slice(2, 0, None, 2).slice(3, 0, None, 2);
  const torch::Tensor x1 = y.slice(2, 1, None, 2).slice(3, 0, None, 2);
  const torch::Tensor x2 = y.slice(2, 0, None, 2).slice(3, 1, None, 2);
  const torch::Tensor x3 = y.slice(2, 1, None, 2).slice(3, 1, None, 2);
  return PrecisionLinear(norm(torch::cat({x0, x1, x2, x3}, -1)), reduction);
}

}  // namespace wtmvs::model
