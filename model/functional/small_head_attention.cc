#include "model/functional/small_head_attention.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include "model/functional/avx2_reductions.h"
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

// Register-tiled pieces of the attention's products for one (window, head)
// pair, each loaded vector serving several rows (four; two in RowDotsTile):
// rows [., D] of q (or grad_out), channel-major keys or values [D, N], [N, N]
// buffers row-major.
//
// out[r, j0 + j] = sum_c a[r, c] bt[c, j0 + j] for rows r < 4 and 8 NV
// columns j (out: row stride N).
template <int D, int NV>
__attribute__((target("avx2,fma"), always_inline)) inline void RowsByColumnsTile(const float* a, const float* bt,
                                                                                int64_t N, int64_t j0, float* out) {
  __m256 acc[4][NV];
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < NV; ++w) acc[r][w] = _mm256_setzero_ps();
  for (int c = 0; c < D; ++c) {
    __m256 bv[NV];
    for (int w = 0; w < NV; ++w) bv[w] = _mm256_loadu_ps(bt + c * N + j0 + 8 * w);
    for (int r = 0; r < 4; ++r) {
      const __m256 x = _mm256_broadcast_ss(a + r * D + c);
      for (int w = 0; w < NV; ++w) acc[r][w] = _mm256_fmadd_ps(x, bv[w], acc[r][w]);
    }
  }
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < NV; ++w) _mm256_storeu_ps(out + r * N + j0 + 8 * w, acc[r][w]);
}

// out[r, :] = sum_c a[r, c] bt[c, :] for 4 rows r over all N columns.
template <int D>
__attribute__((target("avx2,fma"), always_inline)) inline void RowsByColumns(const float* a, const float* bt,
                                                                            int64_t N, float* out) {
  int64_t j0 = 0;
  for (; j0 + 16 <= N; j0 += 16) RowsByColumnsTile<D, 2>(a, bt, N, j0, out);
  if (j0 < N) RowsByColumnsTile<D, 1>(a, bt, N, j0, out);  // N is a multiple of 8
}

// out[r, :] = scale * sum_l a(l, r) b[l, :] for 4 rows r of out [., D]
// (D = 8 or 16), a(l, r) at a + l * a_step + r * a_stride, b rows [N, D].
template <int D>
__attribute__((target("avx2,fma"), always_inline)) inline void WeightedRowsTile(const float* a, int64_t a_step,
                                                                               int64_t a_stride, const float* b,
                                                                               int64_t N, float scale, float* out) {
  constexpr int DV = D / 8;
  __m256 acc[4][DV];
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < DV; ++w) acc[r][w] = _mm256_setzero_ps();
  for (int64_t l = 0; l < N; ++l) {
    __m256 bv[DV];
    for (int w = 0; w < DV; ++w) bv[w] = _mm256_loadu_ps(b + l * D + 8 * w);
    for (int r = 0; r < 4; ++r) {
      const __m256 x = _mm256_broadcast_ss(a + l * a_step + r * a_stride);
      for (int w = 0; w < DV; ++w) acc[r][w] = _mm256_fmadd_ps(x, bv[w], acc[r][w]);
    }
  }
  const __m256 vs = _mm256_set1_ps(scale);
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < DV; ++w) _mm256_storeu_ps(out + r * D + 8 * w, _mm256_mul_ps(acc[r][w], vs));
}

// out[r, c] = sum_l m[r, l] bt[c, l] for 2 rows r of out [., D]
// (narrow heads: 2 D accumulators), m rows [., N], bt [D, N]: dot products
// over l, eight at a time.
template <int D>
__attribute__((target("avx2,fma"), always_inline)) inline void RowDotsTile(const float* m, const float* bt, int64_t N,
                                                                          float* out) {
  __m256 acc[2][D];
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < D; ++c) acc[r][c] = _mm256_setzero_ps();
  for (int64_t l = 0; l < N; l += kLanes) {
    const __m256 m0 = _mm256_loadu_ps(m + l), m1 = _mm256_loadu_ps(m + N + l);
    for (int c = 0; c < D; ++c) {
      const __m256 bv = _mm256_loadu_ps(bt + c * N + l);
      acc[0][c] = _mm256_fmadd_ps(m0, bv, acc[0][c]);
      acc[1][c] = _mm256_fmadd_ps(m1, bv, acc[1][c]);
    }
  }
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < D; ++c) out[r * D + c] = HorizontalSum(acc[r][c]);
}

// outt[c, j0 + j] = scale * sum_i m[i, j0 + j] a[i, c] for all c < D and 8
// NV columns j (narrow heads: D x NV accumulators), m [N, N] row-major, a
// rows [N, D]; outt [D, N].
template <int D, int NV>
__attribute__((target("avx2,fma"), always_inline)) inline void ColumnsByRowsTile(const float* m, const float* a,
                                                                                int64_t N, int64_t j0, float scale,
                                                                                float* outt) {
  __m256 acc[D][NV];
  for (int c = 0; c < D; ++c)
    for (int w = 0; w < NV; ++w) acc[c][w] = _mm256_setzero_ps();
  for (int64_t i = 0; i < N; ++i) {
    __m256 mv[NV];
    for (int w = 0; w < NV; ++w) mv[w] = _mm256_loadu_ps(m + i * N + j0 + 8 * w);
    for (int c = 0; c < D; ++c) {
      const __m256 x = _mm256_broadcast_ss(a + i * D + c);
      for (int w = 0; w < NV; ++w) acc[c][w] = _mm256_fmadd_ps(x, mv[w], acc[c][w]);
    }
  }
  const __m256 vs = _mm256_set1_ps(scale);
  for (int c = 0; c < D; ++c)
    for (int w = 0; w < NV; ++w) _mm256_storeu_ps(outt + c * N + j0 + 8 * w, _mm256_mul_ps(acc[c][w], vs));
}

// ColumnsByRowsTile over all N columns: outt [D, N] = scale (m^T a)^T.
template <int D>
__attribute__((target("avx2,fma"), always_inline)) inline void ColumnsByRows(const float* m, const float* a, int64_t N,
                                                                            float scale, float* outt) {
  constexpr int NV = D <= 4 ? 2 : 1;
  int64_t j0 = 0;
  for (; j0 + 8 * NV <= N; j0 += 8 * NV) ColumnsByRowsTile<D, NV>(m, a, N, j0, scale, outt);
  for (; j0 < N; j0 += 8) ColumnsByRowsTile<D, 1>(m, a, N, j0, scale, outt);
}

// kt = scale k^T and, where vt is given, vt = v^T: the pair's keys and
// values channel-major [D, N] from their rows [N, D].
template <int D>
inline void ChannelMajor(const float* k, const float* v, int64_t N, float scale, float* kt, float* vt) {
  for (int64_t j = 0; j < N; ++j) {
    for (int c = 0; c < D; ++c) {
      kt[c * N + j] = k[j * D + c] * scale;
      if (vt) vt[c * N + j] = v[j * D + c];
    }
  }
}

// The backward of one (window, head) pair, from its forward's q, k, v [N, D],
// terms, out [N, D] and log-sum-exp [N], and grad_out [N, D]: with p the
// softmax (recomputed as exp(s - lse)), dp = grad_out v^T, ds = p (dp -
// rowsum(grad_out * out)):
//   grad_q = scale ds k, grad_k = scale ds^T q, grad_v = p^T grad_out,
//   grad_term += ds (the bias's gradient, summed over the windows by the caller),
// as register-tiled products over two [N, N] buffers (the pair's p and ds, in
// L2): s and dp four rows at a time (RowsByColumns), p and ds from them, then
// the three gradients (WeightedRowsTile for heads of 8 or 16 channels;
// RowDotsTile and ColumnsByRows for narrower ones). kt, vt: [D, N]; delta: [N].
template <int D>
__attribute__((target("avx2,fma"))) void AttendPairBackward(
    const float* q, const float* k, const float* v, const float* term_a, const float* term_b, const float* out,
    const float* lse, const float* grad_out, int64_t N, float scale, float* kt, float* vt, float* delta,
    float* p_buf, float* ds_buf, float* grad_q, float* grad_k, float* grad_v, float* grad_term) {
  ChannelMajor<D>(k, v, N, scale, kt, vt);
  for (int64_t i = 0; i < N; ++i) {
    float d = 0.f;
    for (int c = 0; c < D; ++c) d += grad_out[i * D + c] * out[i * D + c];
    delta[i] = d;
  }
  for (int64_t i0 = 0; i0 < N; i0 += 4) {  // N is a multiple of 8
    RowsByColumns<D>(q + i0 * D, kt, N, p_buf + i0 * N);          // s, before its terms
    RowsByColumns<D>(grad_out + i0 * D, vt, N, ds_buf + i0 * N);  // dp
    for (int64_t i = i0; i < i0 + 4; ++i) {
      const __m256 vlse = _mm256_broadcast_ss(lse + i), vdelta = _mm256_broadcast_ss(delta + i);
      float* pr = p_buf + i * N;
      float* dr = ds_buf + i * N;
      for (int64_t j = 0; j < N; j += kLanes) {
        __m256 s = _mm256_loadu_ps(pr + j);
        if (term_a) s = _mm256_add_ps(s, _mm256_loadu_ps(term_a + i * N + j));
        if (term_b) s = _mm256_add_ps(s, _mm256_loadu_ps(term_b + i * N + j));
        const __m256 p = ExpNonPositive(_mm256_min_ps(_mm256_sub_ps(s, vlse), _mm256_setzero_ps()));
        const __m256 ds = _mm256_mul_ps(p, _mm256_sub_ps(_mm256_loadu_ps(dr + j), vdelta));
        _mm256_storeu_ps(pr + j, p);
        _mm256_storeu_ps(dr + j, ds);
        if (grad_term) {
          float* gt = grad_term + i * N + j;
          _mm256_storeu_ps(gt, _mm256_add_ps(_mm256_loadu_ps(gt), ds));
        }
      }
    }
  }
  if constexpr (D % 8 == 0) {
    for (int64_t r0 = 0; r0 < N; r0 += 4) {
      WeightedRowsTile<D>(ds_buf + r0 * N, 1, N, k, N, scale, grad_q + r0 * D);  // a(l, r) = ds[r0 + r, l]
      WeightedRowsTile<D>(ds_buf + r0, N, 1, q, N, scale, grad_k + r0 * D);      // a(l, r) = ds[l, r0 + r]
      WeightedRowsTile<D>(p_buf + r0, N, 1, grad_out, N, 1.f, grad_v + r0 * D);  // a(l, r) = p[l, r0 + r]
    }
  } else {  // narrow heads: grad_q as dot products; grad_k^T, grad_v^T [D, N] as row sums
    for (int64_t r0 = 0; r0 < N; r0 += 2) RowDotsTile<D>(ds_buf + r0 * N, kt, N, grad_q + r0 * D);  // kt holds scale k
    float* gkt = kt;  // kt and vt are no longer needed: they take grad_k^T and grad_v^T
    float* gvt = vt;
    ColumnsByRows<D>(ds_buf, q, N, scale, gkt);
    ColumnsByRows<D>(p_buf, grad_out, N, 1.f, gvt);
    for (int64_t j = 0; j < N; ++j) {
      for (int c = 0; c < D; ++c) {
        grad_k[j * D + c] = gkt[c * N + j];
        grad_v[j * D + c] = gvt[c * N + j];
      }
    }
  }
}

// One (window, head) pair: q, k, v [N, D] rows, term rows [N, N] each added
// to the scores (up to two terms; null: none), out [N, D], lse [N] (null:
// not kept). Four queries at a time: their scores (RowsByColumns, into
// `scores` [4, N]), each row's maximum, exp and sum, then out = p v divided
// by the sums: WeightedRowsTile over the four rows' p for heads of 8 or 16
// channels; for narrower ones in the exp's own pass over the row (D
// accumulators: there the exp is most of the work, and a separate tiled p v
// was slower, docs/benchmarks.md). kt, vt: [D, N] buffers (vt filled and
// read for narrow heads only).
template <int D>
__attribute__((target("avx2,fma"))) void AttendPair(const float* q, const float* k, const float* v,
                                                  const float* term_a, const float* term_b, int64_t N, float scale,
                                                  float* kt, float* vt, float* scores, float* out, float* lse) {
  ChannelMajor<D>(k, v, N, scale, kt, D % 8 == 0 ? nullptr : vt);  // heads of 8 or 16 read v by rows
  for (int64_t i0 = 0; i0 < N; i0 += 4) {
    RowsByColumns<D>(q + i0 * D, kt, N, scores);
    float inv[4];
    for (int r = 0; r < 4; ++r) {
      float* sr = scores + r * N;
      const float* ta = term_a ? term_a + (i0 + r) * N : nullptr;
      const float* tb = term_b ? term_b + (i0 + r) * N : nullptr;
      __m256 vmax = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
      for (int64_t j = 0; j < N; j += kLanes) {
        __m256 s = _mm256_loadu_ps(sr + j);
        if (ta) s = _mm256_add_ps(s, _mm256_loadu_ps(ta + j));
        if (tb) s = _mm256_add_ps(s, _mm256_loadu_ps(tb + j));
        _mm256_storeu_ps(sr + j, s);
        vmax = _mm256_max_ps(vmax, s);
      }
      const float row_max = HorizontalMax(vmax);
      const __m256 m = _mm256_set1_ps(row_max);
      __m256 sum = _mm256_setzero_ps();
      if constexpr (D % 8 == 0) {  // p kept for the tiled p v below
        for (int64_t j = 0; j < N; j += kLanes) {
          const __m256 p = ExpNonPositive(_mm256_sub_ps(_mm256_loadu_ps(sr + j), m));
          _mm256_storeu_ps(sr + j, p);
          sum = _mm256_add_ps(sum, p);
        }
      } else {  // narrow heads: p v in the same pass, D accumulators
        __m256 acc[D];
        for (int c = 0; c < D; ++c) acc[c] = _mm256_setzero_ps();
        for (int64_t j = 0; j < N; j += kLanes) {
          const __m256 p = ExpNonPositive(_mm256_sub_ps(_mm256_loadu_ps(sr + j), m));
          sum = _mm256_add_ps(sum, p);
          for (int c = 0; c < D; ++c) acc[c] = _mm256_fmadd_ps(p, _mm256_loadu_ps(vt + c * N + j), acc[c]);
        }
        for (int c = 0; c < D; ++c) out[(i0 + r) * D + c] = HorizontalSum(acc[c]);
      }
      const float total = HorizontalSum(sum);
      inv[r] = 1.f / total;
      if (lse) lse[i0 + r] = row_max + std::log(total);
    }
    float* o = out + i0 * D;
    if constexpr (D % 8 == 0) WeightedRowsTile<D>(scores, 1, N, v, N, 1.f, o);  // a(l, r) = p[r, l]
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < D; ++c) o[r * D + c] *= inv[r];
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
    std::vector<float> kt(D * N), vt(D * N), scores(4 * N);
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
    std::vector<float> kt(D * N), vt(D * N), delta(N), p_buf(N * N), ds_buf(N * N);
    float* parts = bias_parts.defined() ? bias_parts.data_ptr<float>() + t * h * N * N : nullptr;
    for (int64_t pair = begin; pair < end; ++pair) {
      const int64_t b = pair / h, head = pair % h;
      const int64_t at = pair * N * D;
      AttendPairBackward<D>(qp + at, kp + at, vp + at, bp ? bp + head * N * N : nullptr,
                            mp ? mp + (b % nW) * N * N : nullptr, op + at, lp + pair * N, gp + at, N, scale, kt.data(),
                            vt.data(), delta.data(), p_buf.data(), ds_buf.data(), gq + at, gk + at, gv + at,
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
