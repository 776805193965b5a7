#include "model/functional/gelu.h"

#include <cmath>

#include <ATen/Parallel.h>

#include "model/functional/avx2_math.h"
#include "model/functional/cpu_features.h"

namespace wtmvs::model {

namespace {

#if defined(__x86_64__) || defined(__i386__)
// a[i] = GELU(h[i]) and, where g is given, g[i] *= GELU'(h[i]) for i in
// [begin, end).
__attribute__((target("avx2,fma"))) void GeluRowsAvx2(const float* h, float* g, float* a, int64_t begin,
                                                       int64_t end) {
  const __m256 half = _mm256_set1_ps(0.5f), sqrt_half = _mm256_set1_ps(0.70710678118654752f),
               minus_half_log2e = _mm256_set1_ps(-0.5f * kLog2e), inv_sqrt_2pi = _mm256_set1_ps(0.39894228040143268f);
  int64_t i = begin;
  for (; i + 8 <= end; i += 8) {
    const __m256 x = _mm256_loadu_ps(h + i);
    const __m256 gauss = Exp2NonPositive(_mm256_mul_ps(minus_half_log2e, _mm256_mul_ps(x, x)));  // e^(-x^2 / 2)
    const __m256 erf = ErfWithExp(_mm256_mul_ps(x, sqrt_half), gauss);  // erf(x / sqrt 2): e^(-(x / sqrt 2)^2)
    const __m256 cdf = _mm256_mul_ps(half, _mm256_add_ps(_mm256_set1_ps(1.f), erf));
    _mm256_storeu_ps(a + i, _mm256_mul_ps(x, cdf));
    if (g) {
      const __m256 slope = _mm256_fmadd_ps(_mm256_mul_ps(x, inv_sqrt_2pi), gauss, cdf);
      _mm256_storeu_ps(g + i, _mm256_mul_ps(_mm256_loadu_ps(g + i), slope));
    }
  }
  for (; i < end; ++i) {
    const float x = h[i], cdf = 0.5f * (1.f + std::erf(x * 0.70710678118654752f));
    a[i] = x * cdf;
    if (g) g[i] *= cdf + x * 0.39894228040143268f * std::exp(-0.5f * x * x);
  }
}
#endif

bool Covered(const torch::Tensor& h) {
  return CpuHasAvx2Fma() && h.device().is_cpu() && h.scalar_type() == torch::kFloat32 && h.is_contiguous();
}

// GELU(h) into a fresh tensor, and grad *= GELU'(h) where grad is given.
torch::Tensor GeluRows(const torch::Tensor& h, float* grad) {
  torch::Tensor a = torch::empty_like(h);
#if defined(__x86_64__) || defined(__i386__)
  const float* hp = h.data_ptr<float>();
  float* ap = a.data_ptr<float>();
  at::parallel_for(0, h.numel(), 32768, [&](int64_t begin, int64_t end) { GeluRowsAvx2(hp, grad, ap, begin, end); });
#endif
  return a;
}

}  // namespace

torch::Tensor Gelu(const torch::Tensor& h) { return Covered(h) ? GeluRows(h, nullptr) : torch::gelu(h); }

torch::Tensor GeluWithBackward(const torch::Tensor& h, torch::Tensor& grad) {
  const bool covered = Covered(h) && grad.scalar_type() == torch::kFloat32 && h.sizes() == grad.sizes() &&
                       grad.is_contiguous();
  if (!covered) {
    grad = torch::gelu_backward(grad, h);
    return torch::gelu(h);
  }
  return GeluRows(h, grad.data_ptr<float>());
}

}  // namespace wtmvs::model
