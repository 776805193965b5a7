// The pair kernels of small_head_attention.cc, written once for any vector
// width: included there once per instruction set, inside a namespace that
// defines S (Avx2Lanes or Avx512Lanes, simd_lanes.h: kLanes = L floats a
// vector) and the macro WTMVS_PAIR_TARGET (the set's target, simd_lanes.h's
// WTMVS_TARGET_AVX2 or WTMVS_TARGET_AVX512). N is a multiple of L.

// The register tiles below, compiled for the same target and always inlined.
#define WTMVS_PAIR_TILE WTMVS_PAIR_TARGET __attribute__((always_inline)) inline
//
// Register-tiled pieces of the attention's products for one (window, head)
// pair, each loaded vector serving several rows (four; two in RowDotsTile):
// rows [., D] of q (or grad_out), channel-major keys or values [D, N], [N, N]
// buffers row-major.

// out[r, j0 + j] = sum_c a[r, c] bt[c, j0 + j] for rows r < 4 and L NV
// columns j (out: row stride N).
template <int D, int NV>
WTMVS_PAIR_TILE void RowsByColumnsTile(const float* a, const float* bt, int64_t N, int64_t j0, float* out) {
  typename S::V acc[4][NV];
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < NV; ++w) acc[r][w] = S::Zero();
  for (int c = 0; c < D; ++c) {
    typename S::V bv[NV];
    for (int w = 0; w < NV; ++w) bv[w] = S::Load(bt + c * N + j0 + S::kLanes * w);
    for (int r = 0; r < 4; ++r) {
      const typename S::V x = S::Broadcast(a + r * D + c);
      for (int w = 0; w < NV; ++w) acc[r][w] = S::Fmadd(x, bv[w], acc[r][w]);
    }
  }
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < NV; ++w) S::Store(out + r * N + j0 + S::kLanes * w, acc[r][w]);
}

// out[r, :] = sum_c a[r, c] bt[c, :] for 4 rows r over all N columns.
template <int D>
WTMVS_PAIR_TILE void RowsByColumns(const float* a, const float* bt, int64_t N, float* out) {
  int64_t j0 = 0;
  for (; j0 + 2 * S::kLanes <= N; j0 += 2 * S::kLanes) RowsByColumnsTile<D, 2>(a, bt, N, j0, out);
  if (j0 < N) RowsByColumnsTile<D, 1>(a, bt, N, j0, out);  // N is a multiple of L
}

// out[r, :] = scale * sum_l a(l, r) b[l, :] for 4 rows r of out [., D]
// (D a multiple of L), a(l, r) at a + l * a_step + r * a_stride, b rows [N, D].
template <int D>
WTMVS_PAIR_TILE void WeightedRowsTile(const float* a, int64_t a_step, int64_t a_stride, const float* b, int64_t N,
                                      float scale, float* out) {
  constexpr int DV = D / S::kLanes;
  typename S::V acc[4][DV];
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < DV; ++w) acc[r][w] = S::Zero();
  for (int64_t l = 0; l < N; ++l) {
    typename S::V bv[DV];
    for (int w = 0; w < DV; ++w) bv[w] = S::Load(b + l * D + S::kLanes * w);
    for (int r = 0; r < 4; ++r) {
      const typename S::V x = S::Broadcast(a + l * a_step + r * a_stride);
      for (int w = 0; w < DV; ++w) acc[r][w] = S::Fmadd(x, bv[w], acc[r][w]);
    }
  }
  const typename S::V vs = S::Set1(scale);
  for (int r = 0; r < 4; ++r)
    for (int w = 0; w < DV; ++w) S::Store(out + r * D + S::kLanes * w, S::Mul(acc[r][w], vs));
}

// out[r, c] = factor sum_l m[r, l] bt[c, l] for 2 rows r of out [., D]
// (narrow heads: 2 D accumulators), m rows [., N], bt [D, N]: dot products
// over l, L at a time.
template <int D>
WTMVS_PAIR_TILE void RowDotsTile(const float* m, const float* bt, int64_t N, float factor, float* out) {
  typename S::V acc[2][D];
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < D; ++c) acc[r][c] = S::Zero();
  for (int64_t l = 0; l < N; l += S::kLanes) {
    const typename S::V m0 = S::Load(m + l), m1 = S::Load(m + N + l);
    for (int c = 0; c < D; ++c) {
      const typename S::V bv = S::Load(bt + c * N + l);
      acc[0][c] = S::Fmadd(m0, bv, acc[0][c]);
      acc[1][c] = S::Fmadd(m1, bv, acc[1][c]);
    }
  }
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < D; ++c) out[r * D + c] = factor * S::Sum(acc[r][c]);
}

// outt[c, j0 + j] = scale * sum_i m[i, j0 + j] a[i, c] for all c < D and L
// NV columns j (narrow heads: D x NV accumulators), m [N, N] row-major, a
// rows [N, D]; outt [D, N].
template <int D, int NV>
WTMVS_PAIR_TILE void ColumnsByRowsTile(const float* m, const float* a, int64_t N, int64_t j0, float scale,
                                       float* outt) {
  typename S::V acc[D][NV];
  for (int c = 0; c < D; ++c)
    for (int w = 0; w < NV; ++w) acc[c][w] = S::Zero();
  for (int64_t i = 0; i < N; ++i) {
    typename S::V mv[NV];
    for (int w = 0; w < NV; ++w) mv[w] = S::Load(m + i * N + j0 + S::kLanes * w);
    for (int c = 0; c < D; ++c) {
      const typename S::V x = S::Broadcast(a + i * D + c);
      for (int w = 0; w < NV; ++w) acc[c][w] = S::Fmadd(x, mv[w], acc[c][w]);
    }
  }
  const typename S::V vs = S::Set1(scale);
  for (int c = 0; c < D; ++c)
    for (int w = 0; w < NV; ++w) S::Store(outt + c * N + j0 + S::kLanes * w, S::Mul(acc[c][w], vs));
}

// ColumnsByRowsTile over all N columns: outt [D, N] = scale (m^T a)^T.
template <int D>
WTMVS_PAIR_TILE void ColumnsByRows(const float* m, const float* a, int64_t N, float scale, float* outt) {
  constexpr int NV = D <= 4 ? 2 : 1;
  int64_t j0 = 0;
  for (; j0 + S::kLanes * NV <= N; j0 += S::kLanes * NV) ColumnsByRowsTile<D, NV>(m, a, N, j0, scale, outt);
  for (; j0 < N; j0 += S::kLanes) ColumnsByRowsTile<D, 1>(m, a, N, j0, scale, outt);
}

// kt = scale k^T and, where vt is given, vt = v^T: the pair's keys and
// values channel-major [D, N] from their rows [N, D].
template <int D>
WTMVS_PAIR_TILE void ChannelMajor(const float* k, const float* v, int64_t N, float scale, float* kt, float* vt) {
  for (int64_t j = 0; j < N; ++j) {
    for (int c = 0; c < D; ++c) {
      kt[c * N + j] = k[j * D + c] * scale;
      if (vt) vt[c * N + j] = v[j * D + c];
    }
  }
}

// Whether heads of D channels are whole vectors (the p v and gradient
// products then run over rows of v, q, k; narrower heads take dot products
// and channel-major sums instead).
template <int D>
constexpr bool kWholeVectorHeads = D % S::kLanes == 0;

// The backward of one (window, head) pair, from its forward's q, k, v [N, D],
// terms, out [N, D] and log-sum-exp [N] (base 2, as AttendPair keeps it),
// and grad_out [N, D]: with p the softmax (recomputed as 2^(s log2 e -
// lse)), dp = grad_out v^T, ds = p (dp - rowsum(grad_out * out)):
//   grad_q = scale ds k, grad_k = scale ds^T q, grad_v = p^T grad_out,
//   grad_term += ds (the bias's gradient, summed over the windows by the caller),
// as register-tiled products over two [N, N] buffers (the pair's p and ds, in
// L2): s log2 e and dp four rows at a time (RowsByColumns), p and ds from them, then
// the three gradients (WeightedRowsTile for heads of whole vectors;
// RowDotsTile and ColumnsByRows for narrower ones). kt, vt: [D, N]; delta: [N].
template <int D>
WTMVS_PAIR_TARGET void AttendPairBackward(const float* q, const float* k, const float* v, const float* term_a,
                                          const float* term_b, const float* out, const float* lse,
                                          const float* grad_out, int64_t N, float scale, float* kt, float* vt,
                                          float* delta, float* p_buf, float* ds_buf, float* grad_q, float* grad_k,
                                          float* grad_v, float* grad_term) {
  ChannelMajor<D>(k, v, N, scale * kLog2e, kt, vt);
  const typename S::V log2e = S::Set1(kLog2e);
  for (int64_t i = 0; i < N; ++i) {
    float d = 0.f;
    for (int c = 0; c < D; ++c) d += grad_out[i * D + c] * out[i * D + c];
    delta[i] = d;
  }
  for (int64_t i0 = 0; i0 < N; i0 += 4) {  // N is a multiple of 8
    RowsByColumns<D>(q + i0 * D, kt, N, p_buf + i0 * N);          // s log2 e, before its terms
    RowsByColumns<D>(grad_out + i0 * D, vt, N, ds_buf + i0 * N);  // dp
    for (int64_t i = i0; i < i0 + 4; ++i) {
      const typename S::V vlse = S::Broadcast(lse + i), vdelta = S::Broadcast(delta + i);
      float* pr = p_buf + i * N;
      float* dr = ds_buf + i * N;
      for (int64_t j = 0; j < N; j += S::kLanes) {
        typename S::V s = S::Load(pr + j);
        if (term_a) s = S::Fmadd(S::Load(term_a + i * N + j), log2e, s);
        if (term_b) s = S::Fmadd(S::Load(term_b + i * N + j), log2e, s);
        const typename S::V p = S::Exp2(S::Min(S::Sub(s, vlse), S::Zero()));
        const typename S::V ds = S::Mul(p, S::Sub(S::Load(dr + j), vdelta));
        S::Store(pr + j, p);
        S::Store(dr + j, ds);
        if (grad_term) {
          float* gt = grad_term + i * N + j;
          S::Store(gt, S::Add(S::Load(gt), ds));
        }
      }
    }
  }
  if constexpr (kWholeVectorHeads<D>) {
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
// by the sums: WeightedRowsTile over the four rows' p for heads of whole
// vectors; for narrower ones in the exp's own pass over the row (D
// accumulators: there the exp is most of the work, and a separate tiled p v
// was slower, docs/benchmarks.md). kt, vt: [D, N] buffers (vt filled and
// read for narrow heads only).
template <int D>
WTMVS_PAIR_TARGET void AttendPair(const float* q, const float* k, const float* v, const float* term_a,
                                  const float* term_b, int64_t N, float scale, float* kt, float* vt, float* scores,
                                  float* out, float* lse) {
  ChannelMajor<D>(k, v, N, scale * kLog2e, kt, kWholeVectorHeads<D> ? nullptr : vt);  // wide heads read v by rows
  const typename S::V log2e = S::Set1(kLog2e);
  for (int64_t i0 = 0; i0 < N; i0 += 4) {
    RowsByColumns<D>(q + i0 * D, kt, N, scores);
    float inv[4];
    for (int r = 0; r < 4; ++r) {
      float* sr = scores + r * N;
      const float* ta = term_a ? term_a + (i0 + r) * N : nullptr;
      const float* tb = term_b ? term_b + (i0 + r) * N : nullptr;
      typename S::V vmax = S::Set1(-std::numeric_limits<float>::infinity());
      for (int64_t j = 0; j < N; j += S::kLanes) {
        typename S::V s = S::Load(sr + j);
        if (ta) s = S::Fmadd(S::Load(ta + j), log2e, s);
        if (tb) s = S::Fmadd(S::Load(tb + j), log2e, s);
        S::Store(sr + j, s);
        vmax = S::Max(vmax, s);
      }
      const float row_max = S::MaxOf(vmax);
      const typename S::V m = S::Set1(row_max);
      typename S::V sum = S::Zero();
      if constexpr (kWholeVectorHeads<D>) {  // p kept for the tiled p v below
        for (int64_t j = 0; j < N; j += S::kLanes) {
          const typename S::V p = S::Exp2(S::Sub(S::Load(sr + j), m));
          S::Store(sr + j, p);
          sum = S::Add(sum, p);
        }
      } else {  // narrow heads: p v in the same pass, D accumulators
        typename S::V acc[D];
        for (int c = 0; c < D; ++c) acc[c] = S::Zero();
        for (int64_t j = 0; j < N; j += S::kLanes) {
          const typename S::V p = S::Exp2(S::Sub(S::Load(sr + j), m));
          sum = S::Add(sum, p);
          for (int c = 0; c < D; ++c) acc[c] = S::Fmadd(p, S::Load(vt + c * N + j), acc[c]);
        }
        for (int c = 0; c < D; ++c) out[(i0 + r) * D + c] = S::Sum(acc[c]);
      }
      const float total = S::Sum(sum);
      inv[r] = 1.f / total;
      if (lse) lse[i0 + r] = row_max + std::log2(total);
    }
    float* o = out + i0 * D;
    if constexpr (kWholeVectorHeads<D>) WeightedRowsTile<D>(scores, 1, N, v, N, 1.f, o);  // a(l, r) = p[r, l]
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < D; ++c) o[r * D + c] *= inv[r];
  }
}

#undef WTMVS_PAIR_TILE
