#include "model/functional/small_head_attention.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <vector>

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include "model/functional/cpu_features.h"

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
                                                  float scale, float* kt, float* vt, float* scores, float* out) {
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
    const __m256 m = _mm256_set1_ps(HorizontalMax(vmax));
    __m256 sum = _mm256_setzero_ps();
    __m256 acc[D];
    for (int c = 0; c < D; ++c) acc[c] = _mm256_setzero_ps();
    for (int64_t j = 0; j < N; j += kLanes) {
      const __m256 p = ExpNonPositive(_mm256_sub_ps(_mm256_loadu_ps(scores + j), m));
      sum = _mm256_add_ps(sum, p);
      for (int c = 0; c < D; ++c) acc[c] = _mm256_fmadd_ps(p, _mm256_loadu_ps(vt + c * N + j), acc[c]);
    }
    const float inv = 1.f / HorizontalSum(sum);
    for (int c = 0; c < D; ++c) out[i * D + c] = HorizontalSum(acc[c]) * inv;
  }
}

template <int D>
void AttendAll(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v, const torch::Tensor& bias,
               const torch::Tensor& mask, torch::Tensor* out) {
  const int64_t B_ = q.size(0), h = q.size(1), N = q.size(2);
  const int64_t nW = mask.defined() ? mask.size(0) : 1;
  const float scale = 1.f / std::sqrt(static_cast<float>(D));
  const float* qp = q.data_ptr<float>();
  const float* kp = k.data_ptr<float>();
  const float* vp = v.data_ptr<float>();
  const float* bp = bias.defined() ? bias.data_ptr<float>() : nullptr;
  const float* mp = mask.defined() ? mask.data_ptr<float>() : nullptr;
  float* op = out->data_ptr<float>();
  at::parallel_for(0, B_ * h, 1, [&](int64_t begin, int64_t end) {
    std::vector<float> kt(D * N), vt(D * N), scores(N);
    for (int64_t pair = begin; pair < end; ++pair) {
      const int64_t b = pair / h, head = pair % h;
      const int64_t at = pair * N * D;
      AttendPair<D>(qp + at, kp + at, vp + at, bp ? bp + head * N * N : nullptr,
                    mp ? mp + (b % nW) * N * N : nullptr, N, scale, kt.data(), vt.data(), scores.data(), op + at);
    }
  });
}
#endif

}  // namespace

void SetSmallHeadAttention(bool enabled) { g_enabled.store(enabled); }

torch::Tensor SmallHeadAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                 const torch::Tensor& bias, const torch::Tensor& mask) {
#if defined(__x86_64__) || defined(__i386__)
  if (!g_enabled.load() || !CpuHasAvx2Fma() || torch::GradMode::is_enabled()) {
    return torch::Tensor();
  }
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
  torch::Tensor out = torch::empty(q.sizes(), q.options());
  switch (d) {
    case 4: AttendAll<4>(qc, kc, vc, bc, mc, &out); break;
    case 8: AttendAll<8>(qc, kc, vc, bc, mc, &out); break;
    default: AttendAll<16>(qc, kc, vc, bc, mc, &out);
  }
  return out;
#else
  (void)q, (void)k, (void)v, (void)bias, (void)mask;
  return torch::Tensor();
#endif
}

}  // namespace wtmvs::model
