#include "model/functional/batch_norm_relu.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include "model/functional/cpu_features.h"
#include "model/functional/parallel_chunks.h"

namespace wtmvs::model {

namespace {

std::atomic<bool> g_enabled{true};

constexpr int64_t kMaxChannels = 64;
constexpr int64_t kMaxVectors = kMaxChannels / 8;
// Rows summed in float before they are added to the double totals.
constexpr int64_t kBlockRows = 256;

#if defined(__x86_64__) || defined(__i386__)

// total[c] += the 8 lanes of a[v] (c = 8 v + lane), for v < nv.
__attribute__((target("avx2"))) void AddToTotals(const __m256* a, int64_t nv, double* total) {
  alignas(32) float lanes[8];
  for (int64_t v = 0; v < nv; ++v) {
    _mm256_store_ps(lanes, a[v]);
    for (int l = 0; l < 8; ++l) total[8 * v + l] += lanes[l];
  }
}

// For rows [begin, end) of x [R, C]: s1[c] += sum(x - k), s2[c] += sum((x - k)^2).
__attribute__((target("avx2,fma"))) void ShiftedSumsAvx2(const float* x, int64_t C, const float* k, int64_t begin,
                                                          int64_t end, double* s1, double* s2) {
  const int64_t nv = C / 8;
  __m256 shift[kMaxVectors];
  for (int64_t v = 0; v < nv; ++v) shift[v] = _mm256_loadu_ps(k + 8 * v);
  for (int64_t r0 = begin; r0 < end; r0 += kBlockRows) {
    __m256 a[kMaxVectors], b[kMaxVectors];
    for (int64_t v = 0; v < nv; ++v) a[v] = b[v] = _mm256_setzero_ps();
    for (int64_t r = r0, r1 = std::min(end, r0 + kBlockRows); r < r1; ++r) {
      const float* row = x + r * C;
      for (int64_t v = 0; v < nv; ++v) {
        const __m256 d = _mm256_sub_ps(_mm256_loadu_ps(row + 8 * v), shift[v]);
        a[v] = _mm256_add_ps(a[v], d);
        b[v] = _mm256_fmadd_ps(d, d, b[v]);
      }
    }
    AddToTotals(a, nv, s1);
    AddToTotals(b, nv, s2);
  }
}

// y = max(0, x scale + shift) for rows [begin, end).
__attribute__((target("avx2,fma"))) void ApplyRowsAvx2(const float* x, int64_t C, const float* scale,
                                                        const float* shift, int64_t begin, int64_t end, float* y) {
  const int64_t nv = C / 8;
  __m256 a[kMaxVectors], b[kMaxVectors];
  for (int64_t v = 0; v < nv; ++v) a[v] = _mm256_loadu_ps(scale + 8 * v), b[v] = _mm256_loadu_ps(shift + 8 * v);
  const __m256 zero = _mm256_setzero_ps();
  for (int64_t r = begin; r < end; ++r) {
    for (int64_t v = 0; v < nv; ++v) {
      const int64_t i = r * C + 8 * v;
      _mm256_storeu_ps(y + i, _mm256_max_ps(zero, _mm256_fmadd_ps(_mm256_loadu_ps(x + i), a[v], b[v])));
    }
  }
}

// The ReLU's gradient where x scale + shift > 0, else 0.
__attribute__((target("avx2,fma"), always_inline)) inline __m256 MaskedGrad(__m256 x, __m256 g, __m256 scale,
                                                                           __m256 shift) {
  return _mm256_and_ps(g, _mm256_cmp_ps(_mm256_fmadd_ps(x, scale, shift), _mm256_setzero_ps(), _CMP_GT_OQ));
}

// For rows [begin, end), with gm the masked gradient: s1[c] += sum(gm),
// s2[c] += sum(gm (x - mean)).
__attribute__((target("avx2,fma"))) void GradSumsAvx2(const float* x, const float* g, int64_t C, const float* scale,
                                                       const float* shift, const float* mean, int64_t begin,
                                                       int64_t end, double* s1, double* s2) {
  const int64_t nv = C / 8;
  __m256 sc[kMaxVectors], sh[kMaxVectors], mu[kMaxVectors];
  for (int64_t v = 0; v < nv; ++v) {
    sc[v] = _mm256_loadu_ps(scale + 8 * v), sh[v] = _mm256_loadu_ps(shift + 8 * v), mu[v] = _mm256_loadu_ps(mean + 8 * v);
  }
  for (int64_t r0 = begin; r0 < end; r0 += kBlockRows) {
    __m256 a[kMaxVectors], b[kMaxVectors];
    for (int64_t v = 0; v < nv; ++v) a[v] = b[v] = _mm256_setzero_ps();
    for (int64_t r = r0, r1 = std::min(end, r0 + kBlockRows); r < r1; ++r) {
      for (int64_t v = 0; v < nv; ++v) {
        const int64_t i = r * C + 8 * v;
        const __m256 xv = _mm256_loadu_ps(x + i);
        const __m256 gm = MaskedGrad(xv, _mm256_loadu_ps(g + i), sc[v], sh[v]);
        a[v] = _mm256_add_ps(a[v], gm);
        b[v] = _mm256_fmadd_ps(gm, _mm256_sub_ps(xv, mu[v]), b[v]);
      }
    }
    AddToTotals(a, nv, s1);
    AddToTotals(b, nv, s2);
  }
}

// dx = scale gm + c2 x + c1 for rows [begin, end).
__attribute__((target("avx2,fma"))) void GradRowsAvx2(const float* x, const float* g, int64_t C, const float* scale,
                                                       const float* shift, const float* c1, const float* c2,
                                                       int64_t begin, int64_t end, float* dx) {
  const int64_t nv = C / 8;
  __m256 sc[kMaxVectors], sh[kMaxVectors], a[kMaxVectors], b[kMaxVectors];
  for (int64_t v = 0; v < nv; ++v) {
    sc[v] = _mm256_loadu_ps(scale + 8 * v), sh[v] = _mm256_loadu_ps(shift + 8 * v);
    a[v] = _mm256_loadu_ps(c1 + 8 * v), b[v] = _mm256_loadu_ps(c2 + 8 * v);
  }
  for (int64_t r = begin; r < end; ++r) {
    for (int64_t v = 0; v < nv; ++v) {
      const int64_t i = r * C + 8 * v;
      const __m256 xv = _mm256_loadu_ps(x + i);
      const __m256 gm = MaskedGrad(xv, _mm256_loadu_ps(g + i), sc[v], sh[v]);
      _mm256_storeu_ps(dx + i, _mm256_fmadd_ps(sc[v], gm, _mm256_fmadd_ps(b[v], xv, a[v])));
    }
  }
}

// Channels-first: a segment of n values of one channel's plane goes through
// the row kernels as n / 8 rows of 8 (the channel's constants in all 8
// lanes), its last n % 8 values scalar.
struct Lanes {
  explicit Lanes(float value) { std::fill(v, v + 8, value); }
  float v[8];
};

// *s1 += sum(x - k), *s2 += sum((x - k)^2).
void ShiftedSumsPlane(const float* x, int64_t n, float k, double* s1, double* s2) {
  double a[8] = {}, b[8] = {};
  ShiftedSumsAvx2(x, 8, Lanes(k).v, 0, n / 8, a, b);
  for (int64_t i = n / 8 * 8; i < n; ++i) a[0] += x[i] - k, b[0] += (x[i] - k) * (x[i] - k);
  for (int l = 0; l < 8; ++l) *s1 += a[l], *s2 += b[l];
}

void ApplyPlane(const float* x, int64_t n, float scale, float shift, float* y) {
  ApplyRowsAvx2(x, 8, Lanes(scale).v, Lanes(shift).v, 0, n / 8, y);
  for (int64_t i = n / 8 * 8; i < n; ++i) y[i] = std::max(0.f, std::fma(x[i], scale, shift));
}

// *s1 += sum(gm), *s2 += sum(gm (x - mean)).
void GradSumsPlane(const float* x, const float* g, int64_t n, float scale, float shift, float mean, double* s1,
                   double* s2) {
  double a[8] = {}, b[8] = {};
  GradSumsAvx2(x, g, 8, Lanes(scale).v, Lanes(shift).v, Lanes(mean).v, 0, n / 8, a, b);
  for (int64_t i = n / 8 * 8; i < n; ++i) {
    const float gm = std::fma(x[i], scale, shift) > 0 ? g[i] : 0.f;
    a[0] += gm, b[0] += gm * (x[i] - mean);
  }
  for (int l = 0; l < 8; ++l) *s1 += a[l], *s2 += b[l];
}

void GradPlane(const float* x, const float* g, int64_t n, float scale, float shift, float c1, float c2, float* dx) {
  GradRowsAvx2(x, g, 8, Lanes(scale).v, Lanes(shift).v, Lanes(c1).v, Lanes(c2).v, 0, n / 8, dx);
  for (int64_t i = n / 8 * 8; i < n; ++i) {
    const float gm = std::fma(x[i], scale, shift) > 0 ? g[i] : 0.f;
    dx[i] = std::fma(scale, gm, std::fma(c2, x[i], c1));
  }
}

#endif

// Per-thread double totals of two per-channel sums, added up.
struct ChannelTotals {
  explicit ChannelTotals(int64_t channels)
      : C(channels), values(static_cast<size_t>(ParallelChunkThreads() * 2 * channels), 0.0) {}
  double* first(int64_t thread) { return values.data() + thread * 2 * C; }
  double* second(int64_t thread) { return first(thread) + C; }
  // The two sums over the threads, [2, C].
  std::vector<double> Sum() const {
    std::vector<double> s(static_cast<size_t>(2 * C), 0.0);
    for (size_t i = 0; i < values.size(); ++i) s[i % (2 * C)] += values[i];
    return s;
  }
  int64_t C;
  std::vector<double> values;
};

torch::Tensor FloatVector(const std::vector<double>& v) {
  torch::Tensor t = torch::empty({static_cast<int64_t>(v.size())}, torch::kFloat32);
  std::copy(v.begin(), v.end(), t.data_ptr<float>());
  return t;
}

// x as the kernels walk it: channels-last rows [R, C] (C a multiple of 8),
// or channels-first planes [N, C, S] cut into segments of up to kSegment.
struct Layout {
  static constexpr int64_t kSegment = 16384;
  explicit Layout(const torch::Tensor& x)
      : channels_last(!x.is_contiguous()),
        C(x.size(1)),
        R(x.numel() / C),
        S(x.numel() / (x.size(0) * C)),
        planes(x.numel() / S),
        segments((S + kSegment - 1) / kSegment) {}
  // The first value of channel c (the shift of its sums).
  float First(const float* x, int64_t c) const { return channels_last ? x[c] : x[c * S]; }
  // f(thread, begin, end) over rows (channels-last) or f(thread, c, offset,
  // length) over plane segments (channels-first), in parallel.
  template <typename Rows, typename Segments>
  void ForEach(Rows&& rows, Segments&& segment) const {
    if (channels_last) return ParallelForChunks(R, rows);
    ParallelForChunks(planes * segments, [&](int64_t t, int64_t begin, int64_t end) {
      for (int64_t u = begin; u < end; ++u) {
        const int64_t plane = u / segments, offset = (u % segments) * kSegment;
        segment(t, plane % C, plane * S + offset, std::min(kSegment, S - offset));
      }
    });
  }
  bool channels_last;
  int64_t C, R, S, planes, segments;
};

#if defined(__x86_64__) || defined(__i386__)

// The batch's per-channel mean and biased variance, in double.
std::pair<std::vector<double>, std::vector<double>> ChannelMoments(const torch::Tensor& x) {
  const Layout layout(x);
  const int64_t C = layout.C;
  const float* xp = x.data_ptr<float>();
  std::vector<float> first(C);  // sums of x - first: they do not cancel
  for (int64_t c = 0; c < C; ++c) first[c] = layout.First(xp, c);
  ChannelTotals totals(C);
  layout.ForEach(
      [&](int64_t t, int64_t begin, int64_t end) {
        ShiftedSumsAvx2(xp, C, first.data(), begin, end, totals.first(t), totals.second(t));
      },
      [&](int64_t t, int64_t c, int64_t offset, int64_t n) {
        ShiftedSumsPlane(xp + offset, n, first[c], totals.first(t) + c, totals.second(t) + c);
      });
  const std::vector<double> sums = totals.Sum();
  std::vector<double> mean(C), var(C);
  for (int64_t c = 0; c < C; ++c) {
    const double m = sums[c] / layout.R;
    mean[c] = first[c] + m;
    var[c] = std::max(0.0, sums[C + c] / layout.R - m * m);
  }
  return {mean, var};
}

// x [N, C, ...] channels-last (4-D) or contiguous; mean and invstd [C] (the
// batch's, not differentiated through: the backward accounts for them).
class BatchNormReLUFunction : public torch::autograd::Function<BatchNormReLUFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight, const torch::Tensor& bias, const torch::Tensor& mean,
                               const torch::Tensor& invstd) {
    const torch::Tensor scale = (weight.detach() * invstd).contiguous();
    const torch::Tensor shift = (bias.detach() - mean * scale).contiguous();
    ctx->save_for_backward({x});
    ctx->saved_data["scale"] = scale;
    ctx->saved_data["shift"] = shift;
    ctx->saved_data["mean"] = mean;
    ctx->saved_data["invstd"] = invstd;
    torch::Tensor y = torch::empty_like(x);  // the same layout
    const Layout layout(x);
    const float *xp = x.data_ptr<float>(), *a = scale.data_ptr<float>(), *b = shift.data_ptr<float>();
    float* yp = y.data_ptr<float>();
    layout.ForEach([&](int64_t, int64_t begin, int64_t end) { ApplyRowsAvx2(xp, layout.C, a, b, begin, end, yp); },
                   [&](int64_t, int64_t c, int64_t offset, int64_t n) {
                     ApplyPlane(xp + offset, n, a[c], b[c], yp + offset);
                   });
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor x = ctx->get_saved_variables()[0];
    const torch::Tensor scale = ctx->saved_data["scale"].toTensor(), shift = ctx->saved_data["shift"].toTensor();
    const torch::Tensor mean = ctx->saved_data["mean"].toTensor(), invstd = ctx->saved_data["invstd"].toTensor();
    const Layout layout(x);
    const int64_t C = layout.C, R = layout.R;
    const torch::Tensor g = grads[0].contiguous(layout.channels_last ? torch::MemoryFormat::ChannelsLast
                                                                     : torch::MemoryFormat::Contiguous);
    torch::Tensor dx = torch::empty_like(x);
    const float *xp = x.data_ptr<float>(), *gp = g.data_ptr<float>(), *sc = scale.data_ptr<float>(),
                *sh = shift.data_ptr<float>(), *mu = mean.data_ptr<float>(), *is = invstd.data_ptr<float>();
    ChannelTotals totals(C);
    layout.ForEach(
        [&](int64_t t, int64_t begin, int64_t end) {
          GradSumsAvx2(xp, gp, C, sc, sh, mu, begin, end, totals.first(t), totals.second(t));
        },
        [&](int64_t t, int64_t c, int64_t offset, int64_t n) {
          GradSumsPlane(xp + offset, gp + offset, n, sc[c], sh[c], mu[c], totals.first(t) + c,
                            totals.second(t) + c);
        });
    const std::vector<double> sums = totals.Sum();
    // x^ = (x - mean) invstd: dgamma = sum(gm x^), dbeta = sum(gm), and
    // dx = scale (gm - dbeta / R - x^ dgamma / R) = scale gm + c2 x + c1.
    std::vector<double> dbeta(C), dgamma(C), c1(C), c2(C);
    for (int64_t c = 0; c < C; ++c) {
      dbeta[c] = sums[c];
      dgamma[c] = sums[C + c] * is[c];
      c2[c] = -static_cast<double>(sc[c]) * is[c] * dgamma[c] / R;
      c1[c] = -static_cast<double>(sc[c]) * dbeta[c] / R - c2[c] * mu[c];
    }
    const torch::Tensor c1t = FloatVector(c1), c2t = FloatVector(c2);
    const float *a = c1t.data_ptr<float>(), *b = c2t.data_ptr<float>();
    float* dxp = dx.data_ptr<float>();
    layout.ForEach(
        [&](int64_t, int64_t begin, int64_t end) { GradRowsAvx2(xp, gp, C, sc, sh, a, b, begin, end, dxp); },
        [&](int64_t, int64_t c, int64_t offset, int64_t n) {
          GradPlane(xp + offset, gp + offset, n, sc[c], sh[c], a[c], b[c], dxp + offset);
        });
    return {dx, FloatVector(dgamma), FloatVector(dbeta), torch::Tensor(), torch::Tensor()};
  }
};

#endif

template <typename BatchNorm>
bool Fused(const torch::Tensor& x, const BatchNorm& bn) {
  const auto& o = bn.options;
  if (!(g_enabled.load() && CpuHasAvx2Fma() && bn.is_training() && o.affine() && o.track_running_stats() &&
        o.momentum().has_value() && x.device().is_cpu() && x.scalar_type() == torch::kFloat32 && x.dim() >= 3 &&
        x.numel() > x.size(1))) {
    return false;
  }
  if (x.is_contiguous()) return true;
  return x.dim() == 4 && x.is_contiguous(torch::MemoryFormat::ChannelsLast) && x.size(1) % 8 == 0 &&
         x.size(1) <= kMaxChannels;
}

template <typename BatchNorm>
torch::Tensor Apply(const torch::Tensor& x, BatchNorm& bn) {
  if (!Fused(x, bn)) return torch::relu(bn.forward(x));
#if defined(__x86_64__) || defined(__i386__)
  const int64_t C = x.size(1), R = x.numel() / C;
  const auto [mean, var] = ChannelMoments(x);
  std::vector<double> invstd(C), unbiased(C);
  for (int64_t c = 0; c < C; ++c) {
    invstd[c] = 1.0 / std::sqrt(var[c] + bn.options.eps());
    unbiased[c] = var[c] * R / (R - 1);
  }
  const torch::Tensor mean_t = FloatVector(mean);
  {
    torch::NoGradGuard no_grad;
    const double m = *bn.options.momentum();
    bn.num_batches_tracked += 1;
    bn.running_mean.mul_(1 - m).add_(mean_t, m);
    bn.running_var.mul_(1 - m).add_(FloatVector(unbiased), m);
  }
  return BatchNormReLUFunction::apply(x, bn.weight, bn.bias, mean_t, FloatVector(invstd));
#else
  return torch::relu(bn.forward(x));
#endif
}

}  // namespace

void SetBatchNormReLUFused(bool enabled) { g_enabled.store(enabled); }

bool BatchNormReLUFused(const torch::Tensor& x, const torch::nn::BatchNorm2dImpl& bn) { return Fused(x, bn); }
bool BatchNormReLUFused(const torch::Tensor& x, const torch::nn::BatchNorm3dImpl& bn) { return Fused(x, bn); }

torch::Tensor BatchNormReLU(const torch::Tensor& x, torch::nn::BatchNorm2dImpl& bn) { return Apply(x, bn); }
torch::Tensor BatchNormReLU(const torch::Tensor& x, torch::nn::BatchNorm3dImpl& bn) { return Apply(x, bn); }

}  // namespace wtmvs::model
