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

// The projection of ProjectPixels for one batch item: reference pixel
// (x, y) at depth z -> source (X, Y, Z) = (rot * (x, y, 1)) * z + trans.
struct Projection {
  float r[9], t[3];
};

// One output pixel: project, sample the channels-last source [Hs, Ws, C]
// bilinearly (grid_sample, align_corners = true, zeros outside), correlate
// with the reference channels and write G outputs `plane` apart and the
// valid flag. Kc: channels at compile time (0: runtime C).
template <int Kc>
inline __attribute__((always_inline)) void Pixel(const Projection& P, float x, float y, float z, const float* src,
                                                 int64_t Hs, int64_t Ws, int64_t C_runtime, const float* ref,
                                                 int64_t groups, float inv, float* out, int64_t plane,
                                                 float* valid) {
  const int64_t C = Kc > 0 ? Kc : C_runtime;
  const float X = (P.r[0] * x + P.r[1] * y + P.r[2]) * z + P.t[0];
  const float Y = (P.r[3] * x + P.r[4] * y + P.r[5]) * z + P.t[1];
  const float Z = (P.r[6] * x + P.r[7] * y + P.r[8]) * z + P.t[2];
  const float safe_z = std::fabs(Z) < 1e-6f ? 1e-6f : Z;
  const float u = X / safe_z, v = Y / safe_z;
  *valid = (Z > 1e-6f && u >= -0.5f && u <= Ws - 0.5f && v >= -0.5f && v <= Hs - 0.5f) ? 1.f : 0.f;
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
    out[g * plane] = acc * inv;
  }
}

// Rows [begin, end) of the B x D x H rows; per-ISA clones (GCC picks at load
// time: AVX-512, AVX2 or the baseline), Pixel inlined into each.
__attribute__((target_clones("avx512f", "avx2", "default"))) void KernelRows(
    const Projection* proj, const float* ref, const float* src, const float* depth, int64_t D, int64_t H,
    int64_t W, int64_t Hs, int64_t Ws, int64_t C, int64_t groups, float* out, float* valid, int64_t begin,
    int64_t end) {
  const float inv = static_cast<float>(groups) / static_cast<float>(C);
  const int64_t plane = D * H * W;
  for (int64_t row = begin; row < end; ++row) {  // row = (b * D + d) * H + y
    const int64_t b = row / (D * H), d = (row / H) % D, y = row % H;
    const float* z = depth + row * W;
    const float* s = src + b * Hs * Ws * C;
    const float* r = ref + (b * H + y) * W * C;
    float* o = out + (b * groups * D + d) * H * W + y * W;
    float* m = valid + row * W;
    const Projection& P = proj[b];
    const float fy = static_cast<float>(y);
    switch (C) {  // the FPN's widths at compile time
      case 8:
        for (int64_t x = 0; x < W; ++x) Pixel<8>(P, x, fy, z[x], s, Hs, Ws, C, r + x * C, groups, inv, o + x, plane, m + x);
        break;
      case 16:
        for (int64_t x = 0; x < W; ++x) Pixel<16>(P, x, fy, z[x], s, Hs, Ws, C, r + x * C, groups, inv, o + x, plane, m + x);
        break;
      case 32:
        for (int64_t x = 0; x < W; ++x) Pixel<32>(P, x, fy, z[x], s, Hs, Ws, C, r + x * C, groups, inv, o + x, plane, m + x);
        break;
      default:
        for (int64_t x = 0; x < W; ++x) Pixel<0>(P, x, fy, z[x], s, Hs, Ws, C, r + x * C, groups, inv, o + x, plane, m + x);
    }
  }
}

// -> [B, G, D, H, W]; *valid [B, D, H, W].
torch::Tensor FusedKernel(const torch::Tensor& ref, const torch::Tensor& src, const torch::Tensor& src_proj,
                          const torch::Tensor& ref_proj, const torch::Tensor& depth, int64_t groups,
                          torch::Tensor* valid) {
  const int64_t B = ref.size(0), C = ref.size(1), H = ref.size(2), W = ref.size(3);
  const int64_t Hs = src.size(2), Ws = src.size(3), D = depth.size(1);
  TORCH_CHECK(depth.size(0) == B && depth.size(2) == H && depth.size(3) == W,
              "WarpedGroupCorrelation: depth ", depth.sizes(), " does not match the reference ", ref.sizes());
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
  const torch::Tensor z = depth.contiguous();
  torch::Tensor out = torch::empty({B, groups, D, H, W}, ref.options());
  torch::Tensor mask = torch::empty({B, D, H, W}, ref.options());
  const float* rp = ref_last.data_ptr<float>();
  const float* sp = src_last.data_ptr<float>();
  const float* zp = z.data_ptr<float>();
  float* op = out.data_ptr<float>();
  float* mp = mask.data_ptr<float>();
  at::parallel_for(0, B * D * H, 1, [&](int64_t begin, int64_t end) {
    KernelRows(proj.data(), rp, sp, zp, D, H, W, Hs, Ws, C, groups, op, mp, begin, end);
  });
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
  TORCH_CHECK(ref.dim() == 4 && src.dim() == 4 && ref.size(0) == src.size(0) && ref.size(1) == src.size(1),
              "WarpedGroupCorrelation expects ref [B, C, H, W] and src [B, C, Hs, Ws], got ", ref.sizes(), " and ",
              src.sizes());
  TORCH_CHECK(ref.size(1) % groups == 0, "WarpedGroupCorrelation: ", groups, " groups do not divide ", ref.size(1),
              " channels");
  if (!UsesFusedWarpCorrelation(ref, src)) {
    return GroupWiseCorrelation(ref, HomographyWarp(src, src_proj, ref_proj, depth, valid), groups);
  }
  torch::NoGradGuard no_grad;
  RECORD_FUNCTION("wtmvs::warped_group_correlation", std::vector<c10::IValue>({ref, depth}));  // FlopCounter
  return FusedKernel(ref, src, src_proj, ref_proj, depth.to(torch::kFloat32), groups, valid);
}

}  // namespace wtmvs::model
