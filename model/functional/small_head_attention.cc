#include "model/functional/small_head_attention.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include "model/functional/cpu_features.h"
#include "model/functional/parallel_chunks.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace wtmvs::model {

namespace {

std::atomic<bool> g_enabled{true};

#if defined(__x86_64__) || defined(__i386__)
constexpr int kLanes = 8;

// e^x for x <= 0 (scores minus their maximum): x = n ln 2 + r, |r| <= ln 2 / 2,
// e^r by its degree-6 Taylor polynomial, 2^n through the exponent bits;
// below -87 (e^x < 1.7e-38) 0.
__attribute__((target("avx2,fma"), always_inline)) inline __m256 ExpNonPositive(__m256 x) {
  const __m256 lower = _mm256_set1_ps(-87.f);
  const __m256 tiny = _mm256_cmp_ps(x, lower, _CMP_LT_OQ);
  x = _mm256_max_ps(x, lower);
  const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  // r = x - n ln 2, ln 2 in two parts (Cody-Waite) so that r stays exact.
  __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);
  r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
  __m256 p = _mm256_set1_ps(1.f / 720);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f / 120));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f / 24));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f / 6));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(0.5f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.f));
  const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_andnot_ps(tiny, _mm256_mul_ps(p, _mm256_castsi256_ps(bits)));
}

__attribute__((target("avx2,fma"), always_inline)) inline float HorizontalSum(__m256 v) {
  const __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(t, _mm_movehdup_ps(t)));
}

__attribute__((target("avx2,fma"), always_inline)) inline float HorizontalMax(__m256 v) {
  const __m128 s = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_max_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_max_ss(t, _mm_movehdup_ps(t)));
}

// One (window, head) pair: q, k, v [N, D] rows, term rows [N, N] each added
// to the scores (up to two terms; null: none), out [N, D].
template <int D>
__attribute__((target("avx2,fma"))) void AttendPair(const float* q, const float* k, const float* v,
                                                  const float* term_a, const float* term_b, int64_t N,
                                                  float scale, float* kt, float* vt, float* scores, float* out,
                                                  float* lse) {
  for (int64_t j = 0; j < N; ++j) {  // keys and values channel-major: [D, N]
    for (int c = 0; c < D; ++c) {
      kt[c * N + j] = k[j * D + c] * scale;
      vt[c * N + j] = v[j * D + c];
    }
  }
  for (int64_t i = 0; i < N; ++i) {
    __m256 qc[D];
    for (int c = 0; c < D; ++c) qc[c] = _mm256_set1_ps(q[i * D + c]);
    const float* ta = term_a ? term_a + i * N : nullptr;
    const float* tb = term_b ? term_b + i * N : nullptr;
    __m256 vmax = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
    for (int64_t j = 0; j < N; j += kLanes) {
      __m256 s = _mm256_mul_ps(qc[0], _mm256_loadu_ps(kt + j));
      for (int c = 1; c < D; ++c) s = _mm256_fmadd_ps(qc[c], _mm256_loadu_ps(kt + c * N + j), s);
      if (ta) s = _mm256_add_ps(s, _mm256_loadu_ps(ta + j));
      if (tb) s = _mm256_add_ps(s, _mm256_loadu_ps(tb + j));
      _mm256_storeu_ps(scores + j, s);
      vmax = _mm256_max_ps(vmax, s);
    }
    const float row_max = HorizontalMax(vmax);
    const __m256 m = _mm256_set1_ps(row_max);
    __m256 sum = _mm256_setzero_ps();
    __m256 acc[D];
    for (int c = 0; c < D; ++c) acc[c] = _mm256_setzero_ps();
    for (int64_t j = 0; j < N; j += kLanes) {
      const __m256 p = ExpNonPositive(_mm256_sub_ps(_mm256_loadu_ps(scores + j), m));
      sum = _mm256_add_ps(sum, p);
      for (int c = 0; c < D; ++c) acc[c] = _mm256_fmadd_ps(p, _mm256_loadu_ps(vt + c * N + j), acc[c]);
    }
    const float total = HorizontalSum(sum), inv = 1.f / total;
    for (int c = 0; c < D; ++c) out[i * D + c] = HorizontalSum(acc[c]) * inv;
    if (lse) lse[i] = row_max + std::log(total);
  }
}

// The backward of one (window, head) pair, from its forward's q, k, v [N, D],
// terms, out [N, D] and log-sum-exp [N], and grad_out [N, D]: with p the
// softmax (recomputed as exp(s - lse)), dp = grad_out v^T, ds = p (dp -
// rowsum(grad_out * out)):
//   grad_q = scale ds k, grad_k = scale ds^T q, grad_v = p^T grad_out,
//   grad_term += ds (the bias's gradient, summed over the windows by the caller).
// kt, vt, gkt, gvt: [D, N] buffers; ds_row: [N].
template <int D>
__attribute__((target("avx2,fma"))) void AttendPairBackward(
    const float* q, const float* k, const float* v, const float* term_a, const float* term_b, const float* out,
    const float* lse, const float* grad_out, int64_t N, float scale, float* kt, float* vt, float* gkt, float* gvt,
    float* ds_row, float* grad_q, float* grad_k, float* grad_v, float* grad_term) {
  for (int64_t j = 0; j < N; ++j) {
    for (int c = 0; c < D; ++c) {
      kt[c * N + j] = k[j * D + c] * scale;
      vt[c * N + j] = v[j * D + c];
      gkt[c * N + j] = 0.f;
      gvt[c * N + j] = 0.f;
    }
  }
  for (int64_t i = 0; i < N; ++i) {
    __m256 qc[D], gc[D];
    float delta = 0.f;
    for (int c = 0; c < D; ++c) {
      qc[c] = _mm256_set1_ps(q[i * D + c]);
      gc[c] = _mm256_set1_ps(grad_out[i * D + c]);
      delta += grad_out[i * D + c] * out[i * D + c];
    }
    const __m256 vdelta = _mm256_set1_ps(delta), vlse = _mm256_set1_ps(lse[i]);
    const float* ta = term_a ? term_a + i * N : nullptr;
    const float* tb = term_b ? term_b + i * N : nullptr;
    __m256 gq[D];
    for (int c = 0; c < D; ++c) gq[c] = _mm256_setzero_ps();
    for (int64_t j = 0; j < N; j += kLanes) {
      __m256 s = _mm256_mul_ps(qc[0], _mm256_loadu_ps(kt + j));
      for (int c = 1; c < D; ++c) s = _mm256_fmadd_ps(qc[c], _mm256_loadu_ps(kt + c * N + j), s);
      if (ta) s = _mm256_add_ps(s, _mm256_loadu_ps(ta + j));
      if (tb) s = _mm256_add_ps(s, _mm256_loadu_ps(tb + j));
      const __m256 p = ExpNonPositive(_mm256_min_ps(_mm256_sub_ps(s, vlse), _mm256_setzero_ps()));
      __m256 dp = _mm256_mul_ps(gc[0], _mm256_loadu_ps(vt + j));
      for (int c = 1; c < D; ++c) dp = _mm256_fmadd_ps(gc[c], _mm256_loadu_ps(vt + c * N + j), dp);
      const __m256 ds = _mm256_mul_ps(p, _mm256_sub_ps(dp, vdelta));
      _mm256_storeu_ps(ds_row + j, ds);
      for (int c = 0; c < D; ++c) {
        gq[c] = _mm256_fmadd_ps(ds, _mm256_loadu_ps(kt + c * N + j), gq[c]);  // kt holds scale k
        _mm256_storeu_ps(gkt + c * N + j, _mm256_fmadd_ps(ds, qc[c], _mm256_loadu_ps(gkt + c * N + j)));
        _mm256_storeu_ps(gvt + c * N + j, _mm256_fmadd_ps(p, gc[c], _mm256_loadu_ps(gvt + c * N + j)));
      }
    }
    for (int c = 0; c < D; ++c) grad_q[i * D + c] = HorizontalSum(gq[c]);
    if (grad_term) {
      float* gt = grad_term + i * N;
      for (int64_t j = 0; j < N; j += kLanes) {
        _mm256_storeu_ps(gt + j, _mm256_add_ps(_mm256_loadu_ps(gt + j), _mm256_loadu_ps(ds_row + j)));
      }
    }
  }
  for (int64_t j = 0; j < N; ++j) {
    for (int c = 0; c < D; ++c) {
      grad_k[j * D + c] = gkt[c * N + j] * scale;
      grad_v[j * D + c] = gvt[c * N + j];
    }
  }
}

template <int D>
void AttendAll(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v, const torch::Tensor& bias,
               const torch::Tensor& mask, torch::Tensor* out, torch::Tensor* lse = nullptr) {
  const int64_t B_ = q.size(0), h = q.size(1), N = q.size(2);
  const int64_t nW = mask.defined() ? mask.size(0) : 1;
  const float scale = 1.f / std::sqrt(static_cast<float>(D));
  const float* qp = q.data_ptr<float>();
  const float* kp = k.data_ptr<float>();
  const float* vp = v.data_ptr<float>();
  const float* bp = bias.defined() ? bias.data_ptr<float>() : nullptr;
  const float* mp = mask.defined() ? mask.data_ptr<float>() : nullptr;
  float* op = out->data_ptr<float>();
  float* lp = lse ? lse->data_ptr<float>() : nullptr;
  at::parallel_for(0, B_ * h, 1, [&](int64_t begin, int64_t end) {
    std::vector<float> kt(D * N), vt(D * N), scores(N);
    for (int64_t pair = begin; pair < end; ++pair) {
      const int64_t b = pair / h, head = pair % h;
      const int64_t at = pair * N * D;
      AttendPair<D>(qp + at, kp + at, vp + at, bp ? bp + head * N * N : nullptr,
                    mp ? mp + (b % nW) * N * N : nullptr, N, scale, kt.data(), vt.data(), scores.data(), op + at,
                    lp ? lp + pair * N : nullptr);
    }
  });
}

// The gradients of q, k, v (as q) and of the bias ([h, N, N], if defined:
// summed over the windows, one buffer per thread) from the saved forward.
template <int D>
void AttendAllBackward(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                       const torch::Tensor& bias, const torch::Tensor& mask, const torch::Tensor& out,
                       const torch::Tensor& lse, const torch::Tensor& grad_out, torch::Tensor* grad_q,
                       torch::Tensor* grad_k, torch::Tensor* grad_v, torch::Tensor* grad_bias) {
  const int64_t B_ = q.size(0), h = q.size(1), N = q.size(2);
  const int64_t nW = mask.defined() ? mask.size(0) : 1;
  const float scale = 1.f / std::sqrt(static_cast<float>(D));
  torch::Tensor bias_parts;
  if (bias.defined()) bias_parts = torch::zeros({ParallelChunkThreads(), h, N, N}, q.options());
  const float* bp = bias.defined() ? bias.data_ptr<float>() : nullptr;
  const float* mp = mask.defined() ? mask.data_ptr<float>() : nullptr;
  const float *qp = q.data_ptr<float>(), *kp = k.data_ptr<float>(), *vp = v.data_ptr<float>();
  const float *op = out.data_ptr<float>(), *lp = lse.data_ptr<float>(), *gp = grad_out.data_ptr<float>();
  float *gq = grad_q->data_ptr<float>(), *gk = grad_k->data_ptr<float>(), *gv = grad_v->data_ptr<float>();
  ParallelForChunks(B_ * h, [&](int64_t t, int64_t begin, int64_t end) {
    std::vector<float> kt(D * N), vt(D * N), gkt(D * N), gvt(D * N), ds(N);
    float* parts = bias_parts.defined() ? bias_parts.data_ptr<float>() + t * h * N * N : nullptr;
    for (int64_t pair = begin; pair < end; ++pair) {
      const int64_t b = pair / h, head = pair % h;
      const int64_t at = pair * N * D;
      AttendPairBackward<D>(qp + at, kp + at, vp + at, bp ? bp + head * N * N : nullptr,
                            mp ? mp + (b % nW) * N * N : nullptr, op + at, lp + pair * N, gp + at, N, scale,
                            kt.data(), vt.data(), gkt.data(), gvt.data(), ds.data(), gq + at, gk + at, gv + at,
                            parts ? parts + head * N * N : nullptr);
    }
  });
  if (bias.defined()) *grad_bias = bias_parts.sum(0);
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

// An empty tensor (a custom function's stand-in for "none") as undefined.
torch::Tensor OrUndefined(const torch::Tensor& t) { return t.numel() > 0 ? t : torch::Tensor(); }

// The kernel under autograd (training): forward as at inference, keeping each
// row's log-sum-exp; backward by AttendAllBackward. Inputs contiguous; bias
// and mask empty where there are none; the mask constant (no gradient).
class SmallHeadAttentionFunction : public torch::autograd::Function<SmallHeadAttentionFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& q, const torch::Tensor& k,
                               const torch::Tensor& v, const torch::Tensor& bias_or_empty,
                               const torch::Tensor& mask_or_empty) {
    const torch::Tensor bias = OrUndefined(bias_or_empty), mask = OrUndefined(mask_or_empty);
    torch::Tensor out = torch::empty(q.sizes(), q.options());
    torch::Tensor lse = torch::empty({q.size(0), q.size(1), q.size(2)}, q.options());
    ByHeadWidth(q.size(3), [&](auto d) { AttendAll<d>(q, k, v, bias, mask, &out, &lse); });
    ctx->save_for_backward({q, k, v, bias, mask, out, lse});
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list s = ctx->get_saved_variables();  // bias, mask: undefined where none
    const torch::Tensor& q = s[0];
    torch::Tensor grad_q = torch::empty_like(q), grad_k = torch::empty_like(q), grad_v = torch::empty_like(q),
                  grad_bias;
    const torch::Tensor grad_out = grads[0].to(torch::kFloat32).contiguous();
    ByHeadWidth(q.size(3), [&](auto d) {
      AttendAllBackward<d>(q, s[1], s[2], s[3], s[4], s[5], s[6], grad_out, &grad_q, &grad_k, &grad_v, &grad_bias);
    });
    return {grad_q, grad_k, grad_v, grad_bias, torch::Tensor()};
  }
};
#endif

}  // namespace

void SetSmallHeadAttention(bool enabled) { g_enabled.store(enabled); }

torch::Tensor SmallHeadAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                 const torch::Tensor& bias, const torch::Tensor& mask) {
#if defined(__x86_64__) || defined(__i386__)
  if (!g_enabled.load() || !CpuHasAvx2Fma()) return torch::Tensor();
  const auto fits = [](const torch::Tensor& t) {
    return !t.defined() || (t.device().is_cpu() && t.scalar_type() == torch::kFloat32);
  };
  if (q.dim() != 4 || !fits(q) || !fits(k) || !fits(v) || !fits(bias) || !fits(mask)) return torch::Tensor();
  const int64_t N = q.size(2), d = q.size(3);
  if (N % kLanes != 0 || !(d == 4 || d == 8 || d == 16) || k.sizes() != q.sizes() || v.sizes() != q.sizes()) {
    return torch::Tensor();
  }
  TORCH_CHECK(!bias.defined() || bias.sizes() == torch::IntArrayRef({q.size(1), N, N}),
              "SmallHeadAttention: bias ", bias.sizes(), " for ", q.sizes());
  TORCH_CHECK(!mask.defined() || (mask.dim() == 3 && mask.size(1) == N && mask.size(2) == N &&
                                  q.size(0) % mask.size(0) == 0),
              "SmallHeadAttention: mask ", mask.sizes(), " for ", q.sizes());
  RECORD_FUNCTION("wtmvs::small_head_attention", std::vector<c10::IValue>({q, k, v}));  // FlopCounter
  const torch::Tensor qc = q.contiguous(), kc = k.contiguous(), vc = v.contiguous();
  const torch::Tensor bc = bias.defined() ? bias.contiguous() : bias, mc = mask.defined() ? mask.contiguous() : mask;
  if (torch::GradMode::is_enabled()) {
    TORCH_CHECK(!mc.defined() || !mc.requires_grad(), "SmallHeadAttention: the mask takes no gradient");
    // A custom function's inputs must be defined: an empty tensor stands for none.
    const torch::Tensor none = torch::empty({0}, q.options());
    return SmallHeadAttentionFunction::apply(qc, kc, vc, bc.defined() ? bc : none, mc.defined() ? mc : none);
  }
  torch::Tensor out = torch::empty(q.sizes(), q.options());
  ByHeadWidth(d, [&](auto width) { AttendAll<width>(qc, kc, vc, bc, mc, &out); });
  return out;
#else
  (void)q, (void)k, (void)v, (void)bias, (void)mask;
  return torch::Tensor();
#endif
}

}  // namespace wtmvs::model
