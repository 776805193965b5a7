#include "model/functional/small_head_attention.h"

#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include "model/functional/avx2_math.h"
#include "model/functional/cpu_features.h"
#include "model/functional/optional_argument.h"
#include "model/functional/parallel_chunks.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace wtmvs::model {

namespace {

std::atomic<bool> g_enabled{true};

#if defined(__x86_64__) || defined(__i386__)
constexpr int kLanes = 8;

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

// out[r, c] = factor sum_l m[r, l] bt[c, l] for 2 rows r of out [., D]
// (narrow heads: 2 D accumulators), m rows [., N], bt [D, N]: dot products
// over l, eight at a time.
template <int D>
__attribute__((target("avx2,fma"), always_inline)) inline void RowDotsTile(const float* m, const float* bt, int64_t N,
                                                                          float factor, float* out) {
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
    for (int c = 0; c < D; ++c) out[r * D + c] = factor * HorizontalSum(acc[r][c]);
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
// terms, out [N, D] and log-sum-exp [N] (base 2, as AttendPair keeps it),
// and grad_out [N, D]: with p the softmax (recomputed as 2^(s log2 e -
// lse)), dp = grad_out v^T, ds = p (dp - rowsum(grad_out * out)):
//   grad_q = scale ds k, grad_k = scale ds^T q, grad_v = p^T grad_out,
//   grad_term += ds (the bias's gradient, summed over the windows by the caller),
// as register-tiled products over two [N, N] buffers (the pair's p and ds, in
// L2): s log2 e and dp four rows at a time (RowsByColumns), p and ds from them, then
// the three gradients (WeightedRowsTile for heads of 8 or 16 channels;
// RowDotsTile and ColumnsByRows for narrower ones). kt, vt: [D, N]; delta: [N].
template <int D>
__attribute__((target("avx2,fma"))) void AttendPairBackward(
    const float* q, const float* k, const float* v, const float* term_a, const float* term_b, const float* out,
    const float* lse, const float* grad_out, int64_t N, float scale, float* kt, float* vt, float* delta,
    float* p_buf, float* ds_buf, float* grad_q, float* grad_k, float* grad_v, float* grad_term) {
  ChannelMajor<D>(k, v, N, scale * kLog2e, kt, vt);
  const __m256 log2e = _mm256_set1_ps(kLog2e);
  for (int64_t i = 0; i < N; ++i) {
    float d = 0.f;
    for (int c = 0; c < D; ++c) d += grad_out[i * D + c] * out[i * D + c];
    delta[i] = d;
  }
  for (int64_t i0 = 0; i0 < N; i0 += 4) {  // N is a multiple of 8
    RowsByColumns<D>(q + i0 * D, kt, N, p_buf + i0 * N);          // s log2 e, before its terms
    RowsByColumns<D>(grad_out + i0 * D, vt, N, ds_buf + i0 * N);  // dp
    for (int64_t i = i0; i < i0 + 4; ++i) {
      const __m256 vlse = _mm256_broadcast_ss(lse + i), vdelta = _mm256_broadcast_ss(delta + i);
      float* pr = p_buf + i * N;
      float* dr = ds_buf + i * N;
      for (int64_t j = 0; j < N; j += kLanes) {
        __m256 s = _mm256_loadu_ps(pr + j);
        if (term_a) s = _mm256_fmadd_ps(_mm256_loadu_ps(term_a + i * N + j), log2e, s);
        if (term_b) s = _mm256_fmadd_ps(_mm256_loadu_ps(term_b + i * N + j), log2e, s);
        const __m256 p = Exp2NonPositive(_mm256_min_ps(_mm256_sub_ps(s, vlse), _mm256_setzero_ps()));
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
    // kt holds scale log2(e) k.
    for (int64_t r0 = 0; r0 < N; r0 += 2) RowDotsTile<D>(ds_buf + r0 * N, kt, N, 1.f / kLog2e, grad_q + r0 * D);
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
// not kept; base 2: log2 of the sum of 2^(s log2 e)). Four queries at a
// time: their scores times log2 e (RowsByColumns, into `scores` [4, N]),
// each row's maximum, 2^ and sum, then out = p v divided
// by the sums: WeightedRowsTile over the four rows' p for heads of 8 or 16
// channels; for narrower ones in the exp's own pass over the row (D
// accumulators: there the exp is most of the work, and a separate tiled p v
// was slower, docs/benchmarks.md). kt, vt: [D, N] buffers (vt filled and
// read for narrow heads only).
template <int D>
__attribute__((target("avx2,fma"))) void AttendPair(const float* q, const float* k, const float* v,
                                                  const float* term_a, const float* term_b, int64_t N, float scale,
                                                  float* kt, float* vt, float* scores, float* out, float* lse) {
  ChannelMajor<D>(k, v, N, scale * kLog2e, kt, D % 8 == 0 ? nullptr : vt);  // heads of 8 or 16 read v by rows
  const __m256 log2e = _mm256_set1_ps(kLog2e);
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
        if (ta) s = _mm256_fmadd_ps(_mm256_loadu_ps(ta + j), log2e, s);
        if (tb) s = _mm256_fmadd_ps(_mm256_loadu_ps(tb + j), log2e, s);
        _mm256_storeu_ps(sr + j, s);
        vmax = _mm256_max_ps(vmax, s);
      }
      const float row_max = HorizontalMax(vmax);
      const __m256 m = _mm256_set1_ps(row_max);
      __m256 sum = _mm256_setzero_ps();
      if constexpr (D % 8 == 0) {  // p kept for the tiled p v below
        for (int64_t j = 0; j < N; j += kLanes) {
          const __m256 p = Exp2NonPositive(_mm256_sub_ps(_mm256_loadu_ps(sr + j), m));
          _mm256_storeu_ps(sr + j, p);
          sum = _mm256_add_ps(sum, p);
        }
      } else {  // narrow heads: p v in the same pass, D accumulators
        __m256 acc[D];
        for (int c = 0; c < D; ++c) acc[c] = _mm256_setzero_ps();
        for (int64_t j = 0; j < N; j += kLanes) {
          const __m256 p = Exp2NonPositive(_mm256_sub_ps(_mm256_loadu_ps(sr + j), m));
          sum = _mm256_add_ps(sum, p);
          for (int c = 0; c < D; ++c) acc[c] = _mm256_fmadd_ps(p, _mm256_loadu_ps(vt + c * N + j), acc[c]);
        }
        for (int c = 0; c < D; ++c) out[(i0 + r) * D + c] = HorizontalSum(acc[c]);
      }
      const float total = HorizontalSum(sum);
      inv[r] = 1.f / total;
      if (lse) lse[i0 + r] = row_max + std::log2(total);
    }
    float* o = out + i0 * D;
    if constexpr (D % 8 == 0) WeightedRowsTile<D>(scores, 1, N, v, N, 1.f, o);  // a(l, r) = p[r, l]
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < D; ++c) o[r * D + c] *= inv[r];
  }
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
  ParallelForChunks(in.windows, [&](int64_t, int64_t begin, int64_t end) {
    WindowBuffers w(h, N, D, 4);  // q, k, v, out
    std::vector<float> kt(D * N), vt(D * N), scores(4 * N);
    for (int64_t b = begin; b < end; ++b) {
      GatherWindow<D>(in.q, in.rows, b, h, w[0]);
      GatherWindow<D>(in.k, in.rows, b, h, w[1]);
      GatherWindow<D>(in.v, in.rows, b, h, w[2]);
      for (int64_t head = 0; head < h; ++head) {
        const int64_t at = head * N * D;
        AttendPair<D>(w[0] + at, w[1] + at, w[2] + at, in.bias ? in.bias + head * N * N : nullptr,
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
        AttendPairBackward<D>(w[0] + at, w[1] + at, w[2] + at, in.bias ? in.bias + head * N * N : nullptr,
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

bool SmallHeadAttentionCovers(int64_t heads, int64_t dim, int64_t N, const torch::TensorOptions& options) {
#if defined(__x86_64__) || defined(__i386__)
  const int64_t d = heads > 0 && dim % heads == 0 ? dim / heads : 0;
  return g_enabled.load() && CpuHasAvx2Fma() && options.device().is_cpu() &&
         options.dtype() == caffe2::TypeMeta::Make<float>() && N % kLanes == 0 && (d == 4 || d == 8 || d == 16);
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
