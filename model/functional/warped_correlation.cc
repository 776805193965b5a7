#include "model/functional/warped_correlation.h"

#include <atomic>
#include <cmath>
#include <vector>

#include <ATen/Parallel.h>
#include <ATen/record_function.h>

#include "model/functional/warping.h"

namespace wtmvs::model {

namespace {

std::atomic<bool> g_fused{true};
std::atomic<bool> g_fused_aggregation{true};

// The projection of ProjectPixels for one batch item: reference pixel
// (x, y) at depth z -> source (X, Y, Z) = (rot * (x, y, 1)) * z + trans.
struct Projection {
  float r[9], t[3];
};

// One output pixel: project, sample the channels-last source [Hs, Ws, C]
// bilinearly (grid_sample, align_corners = true, zeros outside), correlate
// with the reference channels into corr[0, groups) (the group means) and
// return the valid flag. Kc: channels at compile time (0: runtime C).
template <int Kc>
inline __attribute__((always_inline)) float Pixel(const Projection& P, float x, float y, float z, const float* src,
                                                  int64_t Hs, int64_t Ws, int64_t C_runtime, const float* ref,
                                                  int64_t groups, float inv, float* corr) {
  const int64_t C = Kc > 0 ? Kc : C_runtime;
  const float X = (P.r[0] * x + P.r[1] * y + P.r[2]) * z + P.t[0];
  const float Y = (P.r[3] * x + P.r[4] * y + P.r[5]) * z + P.t[1];
  const float Z = (P.r[6] * x + P.r[7] * y + P.r[8]) * z + P.t[2];
  const float safe_z = std::fabs(Z) < 1e-6f ? 1e-6f : Z;
  const float u = X / safe_z, v = Y / safe_z;
  const float valid = (Z > 1e-6f && u >= -0.5f && u <= Ws - 0.5f && v >= -0.5f && v <= Hs - 0.5f) ? 1.f : 0.f;
  float s[Kc > 0 ? Kc : 64];  // C <= 64 (UsesFusedWarpCorrelation)
  for (int64_t c = 0; c < C; ++c) s[c] = 0.f;
  // Also rejects NaN: every tap would fall outside.
  if (u > -1.f && u < static_cast<float>(Ws) && v > -1.f && v < static_cast<float>(Hs)) {
    const float x0f = std::floor(u), y0f = std::floor(v);
    const int64_t x0 = static_cast<int64_t>(x0f), y0 = static_cast<int64_t>(y0f);
    const float ax = u - x0f, ay = v - y0f;
    const float w00 = (1.f - ax) * (1.f - ay), w01 = ax * (1.f - ay), w10 = (1.f - ax) * ay, w11 = ax * ay;
    if (x0 >= 0 && x0 + 1 < Ws && y0 >= 0 && y0 + 1 < Hs) {  // interior: all four taps
      const float* a = src + (y0 * Ws + x0) * C;
      const float* b = a + C;
      const float* c2 = a + Ws * C;
      const float* d2 = c2 + C;
      for (int64_t c = 0; c < C; ++c) s[c] = w00 * a[c] + w01 * b[c] + w10 * c2[c] + w11 * d2[c];
    } else {
      const int64_t xs[2] = {x0, x0 + 1}, ys[2] = {y0, y0 + 1};
      const float ws[4] = {w00, w01, w10, w11};
      for (int j = 0; j < 2; ++j) {
        if (ys[j] < 0 || ys[j] >= Hs) continue;
        for (int i = 0; i < 2; ++i) {
          if (xs[i] < 0 || xs[i] >= Ws) continue;
          const float w = ws[2 * j + i];
          const float* t = src + (ys[j] * Ws + xs[i]) * C;
          for (int64_t c = 0; c < C; ++c) s[c] += w * t[c];
        }
      }
    }
  }
  const int64_t Cg = C / groups;
  for (int64_t g = 0; g < groups; ++g) {
    float acc = 0.f;
    for (int64_t c = g * Cg; c < (g + 1) * Cg; ++c) acc += ref[c] * s[c];
    corr[g] = acc * inv;
  }
  return valid;
}

// Where a row's results go: written out (correlation [B, G, D, H, W] and
// valid [B, D, H, W]), or accumulated into the cost volume's weighted sums
// (numerator [B, G, D, H, W] += w * correlation, denominator [B, D, H, W] +=
// w, w = view weight [B, H, W] (null: 1) * valid).
struct Sink {
  float* out = nullptr;
  float* valid = nullptr;
  const float* view_weight = nullptr;
  float* numerator = nullptr;
  float* denominator = nullptr;
};

// Pixels x in [0, W) of one row; `o` offsets the row's first value in the
// [B, G, D, H, W] outputs, `m` in the [B, D, H, W] ones, `vw` in the weights.
template <int Kc>
inline __attribute__((always_inline)) void Row(const Projection& P, float fy, const float* z, const float* s,
                                               int64_t Hs, int64_t Ws, int64_t C, const float* r, int64_t groups,
                                               float inv, int64_t W, int64_t plane, const Sink& sink, int64_t o,
                                               int64_t m, int64_t vw) {
  float corr[64];  // groups <= C <= 64
  for (int64_t x = 0; x < W; ++x) {
    const float valid = Pixel<Kc>(P, static_cast<float>(x), fy, z[x], s, Hs, Ws, C, r + x * C, groups, inv, corr);
    if (sink.numerator == nullptr) {
      for (int64_t g = 0; g < groups; ++g) sink.out[o + x + g * plane] = corr[g];
      sink.valid[m + x] = valid;
      continue;
    }
    const float w = valid * (sink.view_weight ? sink.view_weight[vw + x] : 1.f);
    if (w == 0.f) continue;
    for (int64_t g = 0; g < groups; ++g) sink.numerator[o + x + g * plane] += w * corr[g];
    sink.denominator[m + x] += w;
  }
}

// Rows [begin, end) of the B x D x H rows; per-ISA clones (GCC picks at load
// time: AVX-512, AVX2 or the baseline), Pixel inlined into each.
__attribute__((target_clones("avx512f", "avx2", "default"))) void KernelRows(
    const Projection* proj, const float* ref, const float* src, const float* depth, int64_t D, int64_t H,
    int64_t W, int64_t Hs, int64_t Ws, int64_t C, int64_t groups, const Sink& sink, int64_t begin, int64_t end) {
  const float inv = static_cast<float>(groups) / static_cast<float>(C);
  const int64_t plane = D * H * W;
  for (int64_t row = begin; row < end; ++row) {  // row = (b * D + d) * H + y
    const int64_t b = row / (D * H), d = (row / H) % D, y = row % H;
    const float* z = depth + row * W;
    const float* s = src + b * Hs * Ws * C;
    const float* r = ref + (b * H + y) * W * C;
    const int64_t o = (b * groups * D + d) * H * W + y * W, m = row * W, vw = (b * H + y) * W;
    const Projection& P = proj[b];
    const float fy = static_cast<float>(y);
    switch (C) {  // the FPN's widths at compile time
      case 8: Row<8>(P, fy, z, s, Hs, Ws, C, r, groups, inv, W, plane, sink, o, m, vw); break;
      case 16: Row<16>(P, fy, z, s, Hs, Ws, C, r, groups, inv, W, plane, sink, o, m, vw); break;
      case 32: Row<32>(P, fy, z, s, Hs, Ws, C, r, groups, inv, W, plane, sink, o, m, vw); break;
      default: Row<0>(P, fy, z, s, Hs, Ws, C, r, groups, inv, W, plane, sink, o, m, vw);
    }
  }
}

// The kernel over every row of ref [B, C, H, W], src [B, C, Hs, Ws], depth
// [B, D, H, W] (float32, CPU) into `sink`.
void RunKernel(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& src_proj,
               const torch::Tensor& ref_proj, const torch::Tensor& depth, int64_t groups, const Sink& sink) {
  const int64_t B = ref.size(0), C = ref.size(1), H = ref.size(2), W = ref.size(3);
  const int64_t Hs = src.size(2), Ws = src.size(3), D = depth.size(1);
  const torch::Tensor m = RelativeProjection(src_proj, ref_proj).to(torch::kFloat32).contiguous();
  std::vector<Projection> proj(B);
  for (int64_t b = 0; b < B; ++b) {
    const float* e = m.data_ptr<float>() + b * 16;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) proj[b].r[3 * i + j] = e[4 * i + j];
      proj[b].t[i] = e[4 * i + 3];
    }
  }
  const torch::Tensor ref_last = ref.permute({0, 2, 3, 1}).contiguous();  // [B, H, W, C]
  const torch::Tensor src_last = src.permute({0, 2, 3, 1}).contiguous();  // [B, Hs, Ws, C]
  const float* rp = ref_last.data_ptr<float>();
  const float* sp = src_last.data_ptr<float>();
  const float* zp = depth.data_ptr<float>();
  at::parallel_for(0, B * D * H, 1, [&](int64_t begin, int64_t end) {
    KernelRows(proj.data(), rp, sp, zp, D, H, W, Hs, Ws, C, groups, sink, begin, end);
  });
}

void CheckInputs(const torch::Tensor& ref, const torch::Tensor& src, int64_t groups) {
  TORCH_CHECK(ref.dim() == 4 && src.dim() == 4 && ref.size(0) == src.size(0) && ref.size(1) == src.size(1),
              "WarpedGroupCorrelation expects ref [B, C, H, W] and src [B, C, Hs, Ws], got ", ref.sizes(), " and ",
              src.sizes());
  TORCH_CHECK(ref.size(1) % groups == 0, "WarpedGroupCorrelation: ", groups, " groups do not divide ", ref.size(1),
              " channels");
}

void CheckDepth(const torch::Tensor& ref, const torch::Tensor& depth) {
  TORCH_CHECK(depth.dim() == 4 && depth.size(0) == ref.size(0) && depth.size(2) == ref.size(2) &&
                  depth.size(3) == ref.size(3),
              "WarpedGroupCorrelation: depth ", depth.sizes(), " does not match the reference ", ref.sizes());
}

// -> [B, G, D, H, W]; *valid [B, D, H, W].
torch::Tensor FusedKernel(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& src_proj,
                          const torch::Tensor& ref_proj, const torch::Tensor& depth, int64_t groups,
                          torch::Tensor* valid) {
  CheckDepth(ref, depth);
  const int64_t B = ref.size(0), H = ref.size(2), W = ref.size(3), D = depth.size(1);
  torch::Tensor out = torch::empty({B, groups, D, H, W}, ref.options());
  torch::Tensor mask = torch::empty({B, D, H, W}, ref.options());
  Sink sink;
  sink.out = out.data_ptr<float>();
  sink.valid = mask.data_ptr<float>();
  RunKernel(ref, src, src_proj, ref_proj, depth.contiguous(), groups, sink);
  if (valid) *valid = mask;
  return out;
}

}  // namespace

torch::Tensor GroupWiseCorrelation(const torch::Tensor& ref, const torch::Tensor& warped, int64_t groups) {
  const int64_t B = warped.size(0), C = warped.size(1), D = warped.size(2), H = warped.size(3), W = warped.size(4);
  TORCH_CHECK(C % groups == 0, "GroupWiseCorrelation: ", groups, " groups do not divide ", C, " channels");
  RECORD_FUNCTION("wtmvs::group_wise_correlation", std::vector<c10::IValue>({warped}));  // FlopCounter
  return (warped * ref.unsqueeze(2)).view({B, groups, C / groups, D, H, W}).mean(2);
}

bool UsesFusedWarpCorrelation(const torch::Tensor& ref, const torch::Tensor& src) {
  const bool needs_grad = torch::GradMode::is_enabled() && (ref.requires_grad() || src.requires_grad());
  return g_fused.load() && !needs_grad && ref.device().is_cpu() && src.device().is_cpu() &&
         ref.scalar_type() == torch::kFloat32 && src.scalar_type() == torch::kFloat32 && ref.size(1) <= 64;
}

void SetFusedWarpCorrelation(bool enabled) { g_fused.store(enabled); }

torch::Tensor WarpedGroupCorrelation(const torch::Tensor& ref, const torch::Tensor& src,
                                     const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                                     const torch::Tensor& depth, int64_t groups, torch::Tensor* valid) {
  CheckInputs(ref, src, groups);
  if (!UsesFusedWarpCorrelation(ref, src)) {
    return GroupWiseCorrelation(ref, HomographyWarp(src, src_proj, ref_proj, depth, valid), groups);
  }
  torch::NoGradGuard no_grad;
  RECORD_FUNCTION("wtmvs::warped_group_correlation", std::vector<c10::IValue>({ref, depth}));  // FlopCounter
  return FusedKernel(ref, src, src_proj, ref_proj, depth.to(torch::kFloat32), groups, valid);
}

void SetFusedViewAggregation(bool enabled) { g_fused_aggregation.store(enabled); }

bool AccumulateWarpedGroupCorrelation(const torch::Tensor& ref, const torch::Tensor& src,
                                      const torch::Tensor& src_proj, const torch::Tensor& ref_proj,
                                      const torch::Tensor& depth, int64_t groups, const torch::Tensor& view_weight,
                                      torch::Tensor* numerator, torch::Tensor* denominator) {
  if (!g_fused_aggregation.load() || !UsesFusedWarpCorrelation(ref, src) || torch::GradMode::is_enabled()) {
    return false;
  }
  CheckInputs(ref, src, groups);
  CheckDepth(ref, depth);
  const int64_t B = ref.size(0), H = ref.size(2), W = ref.size(3), D = depth.size(1);
  if (!numerator->defined()) *numerator = torch::zeros({B, groups, D, H, W}, ref.options());
  if (!denominator->defined()) *denominator = torch::zeros({B, 1, D, H, W}, ref.options());
  TORCH_CHECK(numerator->is_contiguous() && numerator->sizes() == torch::IntArrayRef({B, groups, D, H, W}) &&
                  denominator->is_contiguous() && denominator->sizes() == torch::IntArrayRef({B, 1, D, H, W}),
              "AccumulateWarpedGroupCorrelation: numerator ", numerator->sizes(), " / denominator ",
              denominator->sizes(), " do not fit [B, G, D, H, W] / [B, 1, D, H, W]");
  RECORD_FUNCTION("wtmvs::warped_group_correlation", std::vector<c10::IValue>({ref, depth}));  // FlopCounter
  torch::Tensor weight;
  if (view_weight.defined()) {
    TORCH_CHECK(view_weight.numel() == B * H * W, "AccumulateWarpedGroupCorrelation: view weight ",
                view_weight.sizes(), " is not [B, 1, H, W]");
    weight = view_weight.to(torch::kFloat32).contiguous();
  }
  Sink sink;
  sink.view_weight = weight.defined() ? weight.data_ptr<float>() : nullptr;
  sink.numerator = numerator->data_ptr<float>();
  sink.denominator = denominator->data_ptr<float>();
  RunKernel(ref, src, src_proj, ref_proj, depth.to(torch::kFloat32).contiguous(), groups, sink);
  return true;
}

}  // namespace wtmvs::model
