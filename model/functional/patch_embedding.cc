#include "model/functional/patch_embedding.h"

#include <algorithm>
#include <atomic>

#include <ATen/Parallel.h>

#include "model/functional/parallel_chunks.h"

namespace wtmvs::model {

namespace {

std::atomic<bool> g_enabled{true};

// Patch geometry: x [B, C, D, H, W] in patches of kd x kh x kw, P = C kd kh kw
// values a patch, ordered (c, i, j, l) as the weight's [E, C, kd, kh, kw].
struct Patches {
  Patches(const torch::Tensor& x, const torch::Tensor& weight)
      : B(x.size(0)), C(x.size(1)), D(x.size(2)), H(x.size(3)), W(x.size(4)), kd(weight.size(2)),
        kh(weight.size(3)), kw(weight.size(4)) {}
  int64_t B, C, D, H, W, kd, kh, kw;
  int64_t Dp() const { return D / kd; }
  int64_t Hp() const { return H / kh; }
  int64_t Wp() const { return W / kw; }
  int64_t P() const { return C * kd * kh * kw; }
  int64_t Tokens() const { return B * Dp() * Hp() * Wp(); }
};

// One row of patches (b, d', h'), r in [0, B D' H'): its W' patches [W', P]
// from the volume (unfold) or back into it (fold), kw values at a time.
template <bool kToPatches, int KW>
void CopyPatchRow(const Patches& g, int64_t r, const float* from, float* to) {
  const int64_t Dp = g.Dp(), Hp = g.Hp(), Wp = g.Wp(), P = g.P(), kw = KW > 0 ? KW : g.kw;
  const int64_t b = r / (Dp * Hp), dp = (r / Hp) % Dp, hp = r % Hp;
  for (int64_t c = 0; c < g.C; ++c)
    for (int64_t i = 0; i < g.kd; ++i)
      for (int64_t j = 0; j < g.kh; ++j) {
        const int64_t row = (((b * g.C + c) * g.D + dp * g.kd + i) * g.H + hp * g.kh + j) * g.W;
        const int64_t column = ((c * g.kd + i) * g.kh + j) * kw;
        for (int64_t wp = 0; wp < Wp; ++wp) {
          const float* src = kToPatches ? from + row + wp * kw : from + wp * P + column;
          float* dst = kToPatches ? to + wp * P + column : to + row + wp * kw;
          for (int64_t l = 0; l < kw; ++l) dst[l] = src[l];
        }
      }
}

template <bool kToPatches>
void CopyPatchRow(const Patches& g, int64_t r, const float* from, float* to) {
  if (g.kw == 4) return CopyPatchRow<kToPatches, 4>(g, r, from, to);  // the Cost Transformer's patches
  CopyPatchRow<kToPatches, 0>(g, r, from, to);
}

// Rows of patches a product takes: ~256 patches (their unfolded values,
// 256 x P floats, in L2), whole rows (a row's W' tokens and the next row's
// are consecutive, so a block of rows is one range of tokens). A row at a
// time the Cost Transformer's products were of 20-80 patches, ~1100 calls a
// training step.
int64_t RowsPerProduct(const Patches& g) { return std::max<int64_t>(1, 256 / g.Wp()); }

// A thread's block of rows of patches [rows W', P] as a tensor (for the products).
torch::Tensor RowBuffer(const Patches& g) { return torch::empty({RowsPerProduct(g) * g.Wp(), g.P()}, torch::kFloat32); }

// CopyPatchRow for rows [r, r + n), the block's patches [n W', P] at `patches`:
// unfolded from the volume (kToPatches) or folded back into it.
template <bool kToPatches>
void CopyPatchRows(const Patches& g, int64_t r, int64_t n, const float* from, float* to) {
  const int64_t row = g.Wp() * g.P();  // floats of one row of patches
  for (int64_t k = 0; k < n; ++k) {
    if constexpr (kToPatches) {
      CopyPatchRow<true>(g, r + k, from, to + k * row);
    } else {
      CopyPatchRow<false>(g, r + k, from + k * row, to);
    }
  }
}

// Calls f(r, n) for the blocks of n rows of patches [r, r + n) in [begin, end).
template <typename F>
void ForEachRowBlock(const Patches& g, int64_t begin, int64_t end, F&& f) {
  const int64_t step = RowsPerProduct(g);
  for (int64_t r = begin; r < end; r += step) f(r, std::min(step, end - r));
}

// tokens [T, E] = patches weight^T + bias, a block of rows of patches at a
// time (their unfolded patches in L2; no [T, P] tensor).
torch::Tensor EmbedRows(const torch::Tensor& x, const torch::Tensor& w2, const torch::Tensor& bias,
                        const Patches& g) {
  torch::Tensor tokens = torch::empty({g.Tokens(), w2.size(0)}, x.options());
  const torch::Tensor wt = w2.t();
  const float* in = x.data_ptr<float>();
  const int64_t Wp = g.Wp();
  ParallelForChunks(g.B * g.Dp() * g.Hp(), [&](int64_t, int64_t begin, int64_t end) {
    torch::NoGradGuard no_grad;  // the products' out= forms (autograd's own thread state aside)
    torch::Tensor buffer = RowBuffer(g);
    ForEachRowBlock(g, begin, end, [&](int64_t r, int64_t n) {
      torch::Tensor patches = buffer.narrow(0, 0, n * Wp);
      CopyPatchRows<true>(g, r, n, in, patches.data_ptr<float>());
      torch::Tensor out = tokens.narrow(0, r * Wp, n * Wp);
      torch::addmm_out(out, bias, patches, wt);
    });
  });
  return tokens;
}

class PatchEmbeddingFunction : public torch::autograd::Function<PatchEmbeddingFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight, const torch::Tensor& bias) {
    const Patches g(x, weight);
    const torch::Tensor w2 = weight.detach().reshape({weight.size(0), g.P()}).contiguous();  // [E, P]
    ctx->save_for_backward({x, weight});
    return EmbedRows(x, w2, bias.detach(), g).view({g.B, g.Dp(), g.Hp(), g.Wp(), weight.size(0)});
  }

  // Per block of rows of patches: grad_patches = grad w2, folded into grad_x; and
  // grad_w2 += grad^T patches (the patches unfolded again), one sum a thread.
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list s = ctx->get_saved_variables();
    const torch::Tensor &x = s[0], &weight = s[1];
    const Patches g(x, weight);
    const int64_t E = weight.size(0);
    const torch::Tensor w2 = weight.detach().reshape({E, g.P()}).contiguous();
    const torch::Tensor grad = grads[0].to(torch::kFloat32).reshape({g.Tokens(), E}).contiguous();  // [T, E]
    const bool want_x = ctx->needs_input_grad(0), want_w = ctx->needs_input_grad(1);
    torch::Tensor grad_x = want_x ? torch::empty(x.sizes(), x.options()) : torch::Tensor();
    torch::Tensor parts = want_w ? torch::zeros({ParallelChunkThreads(), E, g.P()}, x.options()) : torch::Tensor();
    const float* in = x.data_ptr<float>();
    const int64_t Wp = g.Wp();
    ParallelForChunks(g.B * g.Dp() * g.Hp(), [&](int64_t t, int64_t begin, int64_t end) {
      torch::NoGradGuard no_grad;
      torch::Tensor buffer = RowBuffer(g);
      ForEachRowBlock(g, begin, end, [&](int64_t r, int64_t n) {
        const torch::Tensor rows = grad.narrow(0, r * Wp, n * Wp);  // [n W', E]
        torch::Tensor patches = buffer.narrow(0, 0, n * Wp);
        float* p = patches.data_ptr<float>();
        if (want_x) {
          torch::mm_out(patches, rows, w2);
          CopyPatchRows<false>(g, r, n, p, grad_x.data_ptr<float>());
        }
        if (want_w) {
          CopyPatchRows<true>(g, r, n, in, p);
          parts[t].addmm_(rows.t(), patches);
        }
      });
    });
    return {grad_x, want_w ? parts.sum(0).view(weight.sizes()) : torch::Tensor(),
            ctx->needs_input_grad(2) ? grad.sum(0) : torch::Tensor()};
  }
};

}  // namespace

void SetPatchEmbedding3d(bool enabled) { g_enabled.store(enabled); }

torch::Tensor PatchEmbedding3d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  if (!g_enabled.load() || !torch::GradMode::is_enabled() || x.dim() != 5 || weight.dim() != 5 ||
      !x.device().is_cpu() || x.scalar_type() != torch::kFloat32 || weight.scalar_type() != torch::kFloat32 ||
      !bias.defined() || weight.size(1) != x.size(1)) {
    return torch::Tensor();
  }
  for (int i = 0; i < 3; ++i) {
    if (x.size(2 + i) % weight.size(2 + i) != 0) return torch::Tensor();
  }
  return PatchEmbeddingFunction::apply(x.contiguous(), weight, bias);
}

}  // namespace wtmvs::model
