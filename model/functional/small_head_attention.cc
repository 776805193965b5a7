#include "model/functional/small_head_attention.h"

#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include "model/functional/cpu_features.h"
#include "model/functional/optional_argument.h"
#include "model/functional/parallel_chunks.h"
#include "model/functional/simd_lanes.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace wtmvs::model {

namespace {

std::atomic<bool> g_enabled{true};
std::atomic<bool> g_avx512{true};

#if defined(__x86_64__) || defined(__i386__)
// The pair kernels at each vector width (small_head_attention_pairs.inc).
namespace avx2 {
using S = Avx2Lanes;
#define WTMVS_PAIR_TARGET WTMVS_TARGET_AVX2
#include "model/functional/small_head_attention_pairs.inc"
#undef WTMVS_PAIR_TARGET
}  // namespace avx2

// GCC 12's AVX-512 intrinsics start their results from _mm512_undefined_ps,
// which -Wmaybe-uninitialized takes for a read of an uninitialised value.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
namespace avx512 {
using S = Avx512Lanes;
#define WTMVS_PAIR_TARGET WTMVS_TARGET_AVX512
#include "model/functional/small_head_attention_pairs.inc"
#undef WTMVS_PAIR_TARGET
}  // namespace avx512
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

// One width's pair kernels, picked once per call (SmallHeadAttentionUsesAvx512).
template <int D>
struct PairKernels {
  decltype(&avx2::AttendPair<D>) forward;
  decltype(&avx2::AttendPairBackward<D>) backward;
};

template <int D>
PairKernels<D> PairKernelsFor(int64_t N) {
  if (SmallHeadAttentionUsesAvx512(N)) return {&avx512::AttendPair<D>, &avx512::AttendPairBackward<D>};
  return {&avx2::AttendPair<D>, &avx2::AttendPairBackward<D>};
}

// Where a window's rows live in the packed [T, S] tensors of
// SmallHeadAttentionRows: window b's row n is row Row(b, n) (a table entry, or
// b N + n), and head `head`'s D channels start at column head D of the
// block's first channel.
struct WindowRows {
  const int32_t* tokens;  // [B_ N], or null for the identity
  int64_t N;
  int64_t Row(int64_t b, int64_t n) const { return tokens ? tokens[b * N + n] : b * N + n; }
};

// One packed block of channels: row t's channels at data + t * stride.
template <typename T>
struct Block {
  T* data;
  int64_t stride;
};

// A window's rows of one block into buf [h, N, D] (each head's rows
// contiguous, as the pair kernels read them), and back: one pass over the
// window's rows, each read or written whole, a head's D channels a fixed-size
// copy (the compiler's vector moves; element by element it cannot rule out
// that the buffers overlap).
template <int D>
void GatherWindow(const Block<const float>& in, const WindowRows& rows, int64_t b, int64_t heads, float* buf) {
  const int64_t N = rows.N;
  for (int64_t n = 0; n < N; ++n) {
    const float* src = in.data + rows.Row(b, n) * in.stride;
    for (int64_t head = 0; head < heads; ++head) {
      std::memcpy(buf + (head * N + n) * D, src + head * D, D * sizeof(float));
    }
  }
}

template <int D>
void ScatterWindow(const float* buf, const WindowRows& rows, int64_t b, int64_t heads, const Block<float>& out) {
  const int64_t N = rows.N;
  for (int64_t n = 0; n < N; ++n) {
    float* dst = out.data + rows.Row(b, n) * out.stride;
    for (int64_t head = 0; head < heads; ++head) {
      std::memcpy(dst + head * D, buf + (head * N + n) * D, D * sizeof(float));
    }
  }
}

// The pairs' inputs: q, k, v blocks, the windows' rows, the terms.
struct AttentionInputs {
  Block<const float> q, k, v;
  WindowRows rows;
  int64_t windows, heads;  // B_, h
  const float* bias;       // [h, N, N] or null
  const float* mask;       // [nW, N, N] or null
  int64_t mask_windows;    // nW
};

// A thread's [h, N, D] buffers for a window, and the pair kernels' own.
struct WindowBuffers {
  WindowBuffers(int64_t heads, int64_t N, int64_t D, int count) : size(heads * N * D), data(count * size) {}
  float* operator[](int i) { return data.data() + i * size; }
  int64_t size;
  std::vector<float> data;
};

template <int D>
void AttendAll(const AttentionInputs& in, const Block<float>& out, float* lse) {
  const int64_t N = in.rows.N, h = in.heads;
  const float scale = 1.f / std::sqrt(static_cast<float>(D));
  const PairKernels<D> kernels = PairKernelsFor<D>(N);
  ParallelForChunks(in.windows, [&](int64_t, int64_t begin, int64_t end) {
    WindowBuffers w(h, N, D, 4);  // q, k, v, out
    std::vector<float> kt(D * N), vt(D * N), scores(4 * N);
    for (int64_t b = begin; b < end; ++b) {
      GatherWindow<D>(in.q, in.rows, b, h, w[0]);
      GatherWindow<D>(in.k, in.rows, b, h, w[1]);
      GatherWindow<D>(in.v, in.rows, b, h, w[2]);
      for (int64_t head = 0; head < h; ++head) {
        const int64_t at = head * N * D;
        kernels.forward(w[0] + at, w[1] + at, w[2] + at, in.bias ? in.bias + head * N * N : nullptr,
                      in.mask ? in.mask + (b % in.mask_windows) * N * N : nullptr, N, scale, kt.data(), vt.data(),
                      scores.data(), w[3] + at, lse ? lse + (b * h + head) * N : nullptr);
      }
      ScatterWindow<D>(w[3], in.rows, b, h, out);
    }
  });
}

// The gradients of q, k, v (blocks laid out as the inputs') and of the bias
// ([h, N, N], if given: summed over the windows, one buffer per thread) from
// the forward's output and log-sum-exp ([B_, h, N]).
template <int D>
void AttendAllBackward(const AttentionInputs& in, const Block<const float>& out, const float* lse,
                       const Block<const float>& grad_out, const Block<float>& grad_q, const Block<float>& grad_k,
                       const Block<float>& grad_v, torch::Tensor* grad_bias) {
  const int64_t N = in.rows.N, h = in.heads;
  const float scale = 1.f / std::sqrt(static_cast<float>(D));
  torch::Tensor bias_parts;
  if (in.bias) bias_parts = torch::zeros({ParallelChunkThreads(), h, N, N}, torch::kFloat32);
  const PairKernels<D> kernels = PairKernelsFor<D>(N);
  ParallelForChunks(in.windows, [&](int64_t t, int64_t begin, int64_t end) {
    WindowBuffers w(h, N, D, 8);  // q, k, v, out, grad_out, grad_q, grad_k, grad_v
    std::vector<float> kt(D * N), vt(D * N), delta(N), p_buf(N * N), ds_buf(N * N);
    float* parts = bias_parts.defined() ? bias_parts.data_ptr<float>() + t * h * N * N : nullptr;
    for (int64_t b = begin; b < end; ++b) {
      GatherWindow<D>(in.q, in.rows, b, h, w[0]);
      GatherWindow<D>(in.k, in.rows, b, h, w[1]);
      GatherWindow<D>(in.v, in.rows, b, h, w[2]);
      GatherWindow<D>(out, in.rows, b, h, w[3]);
      GatherWindow<D>(grad_out, in.rows, b, h, w[4]);
      for (int64_t head = 0; head < h; ++head) {
        const int64_t at = head * N * D;
        kernels.backward(w[0] + at, w[1] + at, w[2] + at, in.bias ? in.bias + head * N * N : nullptr,
                              in.mask ? in.mask + (b % in.mask_windows) * N * N : nullptr, w[3] + at,
                              lse + (b * h + head) * N, w[4] + at, N, scale, kt.data(), vt.data(), delta.data(),
                              p_buf.data(), ds_buf.data(), w[5] + at, w[6] + at, w[7] + at,
                              parts ? parts + head * N * N : nullptr);
      }
      ScatterWindow<D>(w[5], in.rows, b, h, grad_q);
      ScatterWindow<D>(w[6], in.rows, b, h, grad_k);
      ScatterWindow<D>(w[7], in.rows, b, h, grad_v);
    }
  });
  if (in.bias) *grad_bias = bias_parts.sum(0);
}

// Calls f(std::integral_constant<int, D>()) for the head width d (4, 8 or 16).
template <typename F>
void ByHeadWidth(int64_t d, F&& f) {
  switch (d) {
    case 4: return f(std::integral_constant<int, 4>());
    case 8: return f(std::integral_constant<int, 8>());
    default: return f(std::integral_constant<int, 16>());
  }
}

const float* DataOrNull(const torch::Tensor& t) { return t.defined() ? t.data_ptr<float>() : nullptr; }

// The attention's channels C: `first` holds q, k, v ([T, 3C]) or, with kv
// ([T, 2C]), q alone ([T, C]).
int64_t AttentionChannels(const torch::Tensor& first, const torch::Tensor& kv) {
  return kv.defined() ? first.size(1) : first.size(1) / 3;
}

// The q, k and v blocks of `first` (and `kv`, if defined) laid out as above:
// the inputs' (T = const float) or their gradients' (T = float).
template <typename T>
void QkvBlocks(const torch::Tensor& first, const torch::Tensor& kv, Block<T>* q, Block<T>* k, Block<T>* v) {
  const int64_t C = AttentionChannels(first, kv);
  T* a = first.data_ptr<float>();
  *q = {a, first.stride(0)};
  if (kv.defined()) {
    *k = {kv.data_ptr<float>(), kv.stride(0)};
    *v = {kv.data_ptr<float>() + C, kv.stride(0)};
  } else {
    *k = {a + C, first.stride(0)};
    *v = {a + 2 * C, first.stride(0)};
  }
}

// The kernels' view of SmallHeadAttentionRows' arguments (checked there).
AttentionInputs InputsOf(const torch::Tensor& first, const torch::Tensor& kv, int64_t heads, int64_t N,
                         const torch::Tensor& tokens, const torch::Tensor& bias, const torch::Tensor& mask) {
  AttentionInputs in;
  QkvBlocks(first, kv, &in.q, &in.k, &in.v);
  in.rows = {tokens.defined() ? tokens.data_ptr<int32_t>() : nullptr, N};
  in.windows = (tokens.defined() ? tokens.numel() : first.size(0)) / N;
  in.heads = heads;
  in.bias = DataOrNull(bias);
  in.mask = DataOrNull(mask);
  in.mask_windows = mask.defined() ? mask.size(0) : 1;
  return in;
}

// The kernel under autograd (training): forward as at inference, keeping each
// row's log-sum-exp; backward by AttendAllBackward, the gradients written
// straight into tensors shaped as the packed inputs (no per-head or per-slice
// pieces for autograd to assemble). Empty tensors stand for an absent kv,
// table, bias or mask; the table and the mask take no gradient.
class SmallHeadAttentionFunction : public torch::autograd::Function<SmallHeadAttentionFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& first,
                               const torch::Tensor& kv_or_empty, const torch::Tensor& tokens_or_empty,
                               const torch::Tensor& bias_or_empty, const torch::Tensor& mask_or_empty, int64_t heads,
                               int64_t N) {
    const torch::Tensor kv = OrUndefined(kv_or_empty), tokens = OrUndefined(tokens_or_empty);
    const torch::Tensor bias = OrUndefined(bias_or_empty), mask = OrUndefined(mask_or_empty);
    const AttentionInputs in = InputsOf(first, kv, heads, N, tokens, bias, mask);
    const int64_t C = AttentionChannels(first, kv);
    torch::Tensor out = torch::empty({first.size(0), C}, first.options());
    torch::Tensor lse = torch::empty({in.windows, heads, N}, first.options());
    ByHeadWidth(C / heads, [&](auto d) { AttendAll<d>(in, {out.data_ptr<float>(), C}, lse.data_ptr<float>()); });
    ctx->save_for_backward({first, kv_or_empty, tokens_or_empty, bias_or_empty, mask_or_empty, out, lse});
    ctx->saved_data["heads"] = heads;
    ctx->saved_data["N"] = N;
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list s = ctx->get_saved_variables();
    const torch::Tensor &first = s[0], kv = OrUndefined(s[1]), &out = s[5], &lse = s[6];
    const int64_t heads = ctx->saved_data["heads"].toInt(), N = ctx->saved_data["N"].toInt();
    const AttentionInputs in = InputsOf(first, kv, heads, N, OrUndefined(s[2]), OrUndefined(s[3]), OrUndefined(s[4]));
    const int64_t C = out.size(1);
    const torch::Tensor grad_out = grads[0].to(torch::kFloat32).contiguous();  // [T, C]
    torch::Tensor grad_first = torch::empty(first.sizes(), first.options());
    torch::Tensor grad_kv = kv.defined() ? torch::empty(kv.sizes(), kv.options()) : torch::Tensor();
    Block<float> grad_q, grad_k, grad_v;
    QkvBlocks(grad_first, grad_kv, &grad_q, &grad_k, &grad_v);
    torch::Tensor grad_bias;
    ByHeadWidth(C / heads, [&](auto d) {
      AttendAllBackward<d>(in, {out.data_ptr<float>(), C}, lse.data_ptr<float>(), {grad_out.data_ptr<float>(), C},
                           grad_q, grad_k, grad_v, &grad_bias);
    });
    return {grad_first, kv.defined() ? grad_kv : torch::Tensor(), torch::Tensor(), grad_bias, torch::Tensor(),
            torch::Tensor(), torch::Tensor()};
  }
};
#endif

bool Fits(const torch::Tensor& t) {
  return !t.defined() || (t.device().is_cpu() && t.scalar_type() == torch::kFloat32);
}

}  // namespace

void SetSmallHeadAttention(bool enabled) { g_enabled.store(enabled); }

void SetSmallHeadAttentionAvx512(bool allowed) { g_avx512.store(allowed); }

bool SmallHeadAttentionUsesAvx512(int64_t N) {
#if defined(__x86_64__) || defined(__i386__)
  return g_avx512.load() && CpuHasAvx512F() && N % Avx512Lanes::kLanes == 0;
#else
  (void)N;
  return false;
#endif
}

bool SmallHeadAttentionCovers(int64_t heads, int64_t dim, int64_t N, const torch::TensorOptions& options) {
#if defined(__x86_64__) || defined(__i386__)
  const int64_t d = heads > 0 && dim % heads == 0 ? dim / heads : 0;
  return g_enabled.load() && CpuHasAvx2Fma() && options.device().is_cpu() &&
         options.dtype() == caffe2::TypeMeta::Make<float>() && N % Avx2Lanes::kLanes == 0 &&
         (d == 4 || d == 8 || d == 16);
#else
  (void)heads, (void)dim, (void)N, (void)options;
  return false;
#endif
}

torch::Tensor SmallHeadAttentionRows(const torch::Tensor& qkv_or_q, const torch::Tensor& kv, int64_t heads, int64_t N,
                                     const torch::Tensor& tokens, const torch::Tensor& bias, const torch::Tensor& mask) {
#if defined(__x86_64__) || defined(__i386__)
  if (qkv_or_q.dim() != 2 || !Fits(qkv_or_q) || !Fits(kv) || !Fits(bias) || !Fits(mask)) return torch::Tensor();
  const int64_t T = qkv_or_q.size(0), C = AttentionChannels(qkv_or_q, kv);
  if (!SmallHeadAttentionCovers(heads, C, N, qkv_or_q.options())) return torch::Tensor();
  TORCH_CHECK(kv.defined() ? kv.dim() == 2 && kv.size(0) == T && kv.size(1) == 2 * C : qkv_or_q.size(1) == 3 * C,
              "SmallHeadAttentionRows: q ", qkv_or_q.sizes(), " and kv ", kv.defined() ? kv.sizes() : at::IntArrayRef());
  TORCH_CHECK(tokens.defined() ? tokens.scalar_type() == torch::kInt32 && tokens.numel() == T : T % N == 0,
              "SmallHeadAttentionRows: ", T, " rows are not whole windows of ", N, " (or the int32 table's size)");
  const int64_t windows = T / N;
  TORCH_CHECK(!bias.defined() || bias.sizes() == torch::IntArrayRef({heads, N, N}), "SmallHeadAttentionRows: bias ",
              bias.sizes(), " for ", heads, " heads of ", N, " tokens");
  TORCH_CHECK(!mask.defined() || (mask.dim() == 3 && mask.size(1) == N && mask.size(2) == N &&
                                  windows % mask.size(0) == 0),
              "SmallHeadAttentionRows: mask ", mask.sizes(), " for ", windows, " windows of ", N);
  // The FlopCounter reads the [B_, h, N, d] shapes of q, k, v.
  const torch::Tensor shape = qkv_or_q.narrow(1, 0, C).view({windows, N, heads, C / heads}).permute({0, 2, 1, 3});
  RECORD_FUNCTION("wtmvs::small_head_attention", std::vector<c10::IValue>({shape, shape, shape}));
  const auto rows = [](const torch::Tensor& t) { return t.defined() && t.stride(1) != 1 ? t.contiguous() : t; };
  const torch::Tensor first = rows(qkv_or_q), kv_rows = rows(kv);
  const torch::Tensor tc = tokens.defined() ? tokens.contiguous() : tokens;
  const torch::Tensor bc = bias.defined() ? bias.contiguous() : bias, mc = mask.defined() ? mask.contiguous() : mask;
  if (torch::GradMode::is_enabled()) {
    TORCH_CHECK(!mc.defined() || !mc.requires_grad(), "SmallHeadAttentionRows: the mask takes no gradient");
    const torch::TensorOptions options = qkv_or_q.options();
    return SmallHeadAttentionFunction::apply(first, NoneAsEmpty(kv_rows, options), NoneAsEmpty(tc, options),
                                             NoneAsEmpty(bc, options), NoneAsEmpty(mc, options), heads, N);
  }
  torch::Tensor out = torch::empty({T, C}, qkv_or_q.options());
  const AttentionInputs in = InputsOf(first, kv_rows, heads, N, tc, bc, mc);
  ByHeadWidth(C / heads, [&](auto d) { AttendAll<d>(in, {out.data_ptr<float>(), C}, nullptr); });
  return out;
#else
  (void)qkv_or_q, (void)kv, (void)heads, (void)N, (void)tokens, (void)bias, (void)mask;
  return torch::Tensor();
#endif
}

torch::Tensor SmallHeadAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                 const torch::Tensor& bias, const torch::Tensor& mask) {
  if (q.dim() != 4 || !Fits(q) || !Fits(k) || !Fits(v) || k.sizes() != q.sizes() || v.sizes() != q.sizes()) {
    return torch::Tensor();
  }
  const int64_t B_ = q.size(0), h = q.size(1), N = q.size(2), d = q.size(3);
  if (!SmallHeadAttentionCovers(h, h * d, N, q.options())) return torch::Tensor();
  // [B_, h, N, d] -> rows [B_ N, h d] (free for heads split off packed rows),
  // side by side as one packed [B_ N, 3 h d].
  const auto rows = [&](const torch::Tensor& t) { return t.permute({0, 2, 1, 3}).reshape({B_ * N, h * d}); };
  const torch::Tensor out = SmallHeadAttentionRows(torch::cat({rows(q), rows(k), rows(v)}, 1), {}, h, N, {}, bias, mask);
  return out.view({B_, N, h, d}).permute({0, 2, 1, 3});
}

}  // namespace wtmvs::model
