#include "model/functional/geo_consistency.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include "model/functional/parallel_chunks.h"
#include "model/functional/warping.h"

namespace wtmvs::model {

namespace {

std::atomic<bool> g_enabled{true};

// The top three rows of a 4 x 4 projection between two views: the point at
// depth z through pixel (x, y) of one lands at m [x z, y z, z, 1] in the other.
struct Rows34 {
  double m[3][4];
};

// RelativeProjection(a, b) (a inverse(b)) for [B, 4, 4] a and b, in double:
// B rows of one batch.
std::vector<Rows34> RelativeProjections(const torch::Tensor& a, const torch::Tensor& b) {
  const torch::Tensor m = RelativeProjection(a.to(torch::kFloat64), b.to(torch::kFloat64)).contiguous();
  std::vector<Rows34> out(m.size(0));
  const double* p = m.data_ptr<double>();
  for (size_t i = 0; i < out.size(); ++i) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) out[i].m[r][c] = p[i * 16 + r * 4 + c];
    }
  }
  return out;
}

// A value and its derivative by the reference pixel's depth.
struct Dual {
  double v, d;
};

// (u, v) = the first two of m [x, y, 1] z + t over the third (the point's
// depth there, `z`), with derivatives from those of x, y and z by the depth.
struct Projected {
  Dual u, v, z;
};

inline Projected Project(const Rows34& p, Dual x, Dual y, Dual depth) {
  Dual q[3];
  for (int r = 0; r < 3; ++r) {
    const double a = p.m[r][0] * x.v + p.m[r][1] * y.v + p.m[r][2];  // m [x, y, 1]
    const double da = p.m[r][0] * x.d + p.m[r][1] * y.d;
    q[r] = {a * depth.v + p.m[r][3], da * depth.v + a * depth.d};
  }
  // ProjectPixels' guard: |z| < 1e-6 divides by 1e-6 (a constant).
  const bool tiny = std::abs(q[2].v) < 1e-6;
  const Dual den = tiny ? Dual{1e-6, 0.0} : q[2];
  const double inv = 1 / den.v, u = q[0].v * inv, v = q[1].v * inv;
  return {{u, (q[0].d - u * den.d) * inv}, {v, (q[1].d - v * den.d) * inv}, q[2]};
}

// The source's ground truth and mask, interleaved ([H, W, 2]: each tap one
// load of both), sampled bilinearly at (u, v) with zeros outside, as
// grid_sample with align_corners and zero padding; the depth with its
// derivatives by u and v (the taps' weights' derivatives, floor held fixed).
struct Sample {
  double mask = 0, depth = 0, du = 0, dv = 0;
};

inline Sample Bilinear(const double* maps, int64_t H, int64_t W, double u, double v) {
  Sample s;
  if (!(u > -1 && u < W && v > -1 && v < H)) return s;  // every tap outside (NaN included)
  const double x0 = std::floor(u), y0 = std::floor(v), fx = u - x0, fy = v - y0;
  const int64_t ix = static_cast<int64_t>(x0), iy = static_cast<int64_t>(y0);
  // Taps outside read a clamped neighbour with weight 0 (no branches).
  const double in_x[2] = {ix >= 0 ? 1.0 : 0.0, ix + 1 < W ? 1.0 : 0.0};
  const double in_y[2] = {iy >= 0 ? 1.0 : 0.0, iy + 1 < H ? 1.0 : 0.0};
  const int64_t cx[2] = {std::max<int64_t>(ix, 0), std::min(ix + 1, W - 1)};
  const int64_t cy[2] = {std::max<int64_t>(iy, 0), std::min(iy + 1, H - 1)};
  const double wx[2] = {(1 - fx) * in_x[0], fx * in_x[1]}, wy[2] = {(1 - fy) * in_y[0], fy * in_y[1]};
  const double sx[2] = {-in_x[0], in_x[1]}, sy[2] = {-in_y[0], in_y[1]};  // d wx / du, d wy / dv
  for (int dy = 0; dy < 2; ++dy) {
    const double* row = maps + cy[dy] * W * 2;
    for (int dx = 0; dx < 2; ++dx) {
      const double depth = row[cx[dx] * 2], mask = row[cx[dx] * 2 + 1];
      s.depth += wx[dx] * wy[dy] * depth;
      s.mask += wx[dx] * wy[dy] * mask;
      s.du += sx[dx] * wy[dy] * depth;
      s.dv += wx[dx] * sy[dy] * depth;
    }
  }
  return s;
}

struct GeoParams {
  double tau_pixels, tau_depth, gamma;
  bool intersection;
};

// One source's term at reference pixel (x, y) of depth d0: whether the pixel
// is in the loss's set, and there Phi and its derivative by d0 (GeoLoss's
// steps, in its order).
struct Term {
  bool in_set = false;
  double phi = 0, dphi = 0;
};

inline Term SourceTerm(const Rows34& to_src, const Rows34& to_ref, const double* maps, int64_t H, int64_t W, double x,
                       double y, double d0, bool ref_valid, const GeoParams& params) {
  Term t;
  if (!(d0 > 0)) return t;
  const Projected src = Project(to_src, {x, 0}, {y, 0}, {d0, 1});
  if (!(src.z.v > 1e-6)) return t;
  const Sample g = Bilinear(maps, H, W, src.u.v, src.v.v);
  if (!(g.mask > 0.999)) return t;
  const Dual d_src{g.depth, g.du * src.u.d + g.dv * src.v.d};
  const Projected back = Project(to_ref, src.u, src.v, d_src);
  const double ex = back.u.v - x, ey = back.v.v - y;
  const double xi_p = std::sqrt(ex * ex + ey * ey);
  const double dxi_p = xi_p > 0 ? (ex * back.u.d + ey * back.v.d) / xi_p : 0;  // norm's backward: 0 at 0
  const double gap = back.z.v - d0;
  const double inv_den = 1 / std::max(d0, 1e-6), dden = d0 >= 1e-6 ? 1 : 0;  // |d0| clamped, d0 > 0
  const double xi_d = std::abs(gap) * inv_den;
  const double sign = gap > 0 ? 1 : (gap < 0 ? -1 : 0);
  const double dxi_d = (sign * (back.z.d - 1) - xi_d * dden) * inv_den;
  const bool good = xi_p < params.tau_pixels && xi_d < params.tau_depth;
  t.in_set = params.intersection ? (ref_valid && good) : (ref_valid || good);
  if (!t.in_set) return t;
  const double sigma = 1 / (1 + std::exp(-(xi_p + params.gamma * xi_d)));
  t.phi = 2 * sigma - 1;
  t.dphi = 2 * sigma * (1 - sigma) * (dxi_p + params.gamma * dxi_d);
  return t;
}

// Per source: the terms' sum and the set's size.
struct SetSums {
  double phi = 0;
  int64_t count = 0;
};

// The loss's value and its gradient by depth [B, H, W] (double) from the
// per-pixel terms, each source's mean over its set, the sources' mean.
struct GeoResult {
  double loss = 0;
  torch::Tensor grad;
};

GeoResult EvaluateGeoLoss(const torch::Tensor& depth, const torch::Tensor& ref_proj, const torch::Tensor& src_projs,
                          const torch::Tensor& src_gt, const torch::Tensor& src_mask, const torch::Tensor& ref_mask,
                          const GeoParams& params) {
  const int64_t B = depth.size(0), H = depth.size(1), W = depth.size(2), S = src_projs.size(1);
  const torch::Tensor d = depth.detach().to(torch::kFloat64).contiguous();
  const torch::Tensor maps = torch::stack({src_gt.to(torch::kFloat64), src_mask.to(torch::kFloat64)}, -1);
  const torch::Tensor valid = (ref_mask.reshape({B, H, W}) > 0.5).to(torch::kUInt8).contiguous();
  std::vector<std::vector<Rows34>> to_src, to_ref;  // [S][B]
  for (int64_t s = 0; s < S; ++s) {
    to_src.push_back(RelativeProjections(src_projs.select(1, s), ref_proj));
    to_ref.push_back(RelativeProjections(ref_proj, src_projs.select(1, s)));
  }
  torch::Tensor deriv = torch::zeros({S, B, H, W}, torch::kFloat64);  // dPhi / d depth inside the sets
  std::vector<SetSums> parts(ParallelChunkThreads() * S);
  const double* dp = d.data_ptr<double>();
  const double* mp = maps.data_ptr<double>();  // [B, S, H, W, 2]
  const uint8_t* vp = valid.data_ptr<uint8_t>();
  double* out = deriv.data_ptr<double>();
  ParallelForChunks(B * H, [&](int64_t thread, int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const int64_t b = row / H, y = row % H;
      for (int64_t s = 0; s < S; ++s) {
        const double* source = mp + (b * S + s) * H * W * 2;
        SetSums sums;  // the row's, then added to the thread's (one cache line for all threads' totals)
        for (int64_t x = 0; x < W; ++x) {
          const int64_t i = row * W + x;
          const Term t = SourceTerm(to_src[s][b], to_ref[s][b], source, H, W, static_cast<double>(x),
                                    static_cast<double>(y), dp[i], vp[i] != 0, params);
          if (!t.in_set) continue;
          sums.phi += t.phi;
          ++sums.count;
          out[s * B * H * W + i] = t.dphi;
        }
        parts[thread * S + s].phi += sums.phi;
        parts[thread * S + s].count += sums.count;
      }
    }
  });
  GeoResult result;
  result.grad = torch::zeros({B, H, W}, torch::kFloat64);
  for (int64_t s = 0; s < S; ++s) {
    SetSums total;
    for (int64_t t = 0; t < ParallelChunkThreads(); ++t) {
      total.phi += parts[t * S + s].phi;
      total.count += parts[t * S + s].count;
    }
    const double scale = 1.0 / (std::max<int64_t>(total.count, 1) * S);
    result.loss += total.phi * scale;
    result.grad.add_(deriv[s], scale);
  }
  return result;
}

// The loss under autograd: forward as above, backward the kept gradient
// times the incoming one (the other inputs take none).
class GeoLossFunction : public torch::autograd::Function<GeoLossFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& depth,
                               const torch::Tensor& ref_proj, const torch::Tensor& src_projs,
                               const torch::Tensor& src_gt, const torch::Tensor& src_mask,
                               const torch::Tensor& ref_mask, double tau_pixels, double tau_depth, double gamma,
                               bool intersection) {
    const GeoResult r = EvaluateGeoLoss(depth, ref_proj, src_projs, src_gt, src_mask, ref_mask,
                                        {tau_pixels, tau_depth, gamma, intersection});
    ctx->saved_data["grad"] = r.grad.to(depth.scalar_type());
    return torch::full({}, r.loss, depth.options());
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor grad = ctx->saved_data["grad"].toTensor() * grads[0];
    return {grad, {}, {}, {}, {}, {}, {}, {}, {}, {}};
  }
};

bool Fits(const torch::Tensor& t) {
  return t.device().is_cpu() && (t.scalar_type() == torch::kFloat32 || t.scalar_type() == torch::kFloat64);
}

}  // namespace

void SetFusedGeoLoss(bool enabled) { g_enabled.store(enabled); }

torch::Tensor FusedGeoLoss(const torch::Tensor& depth, const torch::Tensor& ref_proj, const torch::Tensor& src_projs,
                           const torch::Tensor& src_gt, const torch::Tensor& src_mask, const torch::Tensor& ref_mask,
                           double tau_pixels, double tau_depth, double gamma, GeoPixelSet pixel_set) {
  if (!g_enabled.load()) return {};
  for (const torch::Tensor* t : {&depth, &ref_proj, &src_projs, &src_gt, &src_mask, &ref_mask}) {
    if (!Fits(*t)) return {};
  }
  for (const torch::Tensor* t : {&ref_proj, &src_projs, &src_gt, &src_mask, &ref_mask}) {
    if (t->requires_grad()) return {};
  }
  TORCH_CHECK(depth.dim() == 3 && src_projs.dim() == 4, "FusedGeoLoss: depth ", depth.sizes(), " is not [B, H, W] or ",
              "the source projections ", src_projs.sizes(), " not [B, S, 4, 4]");
  const int64_t B = depth.size(0), H = depth.size(1), W = depth.size(2), S = src_projs.size(1);
  TORCH_CHECK(ref_proj.sizes() == torch::IntArrayRef({B, 4, 4}) &&
                  src_projs.sizes() == torch::IntArrayRef({B, S, 4, 4}) &&
                  src_gt.sizes() == torch::IntArrayRef({B, S, H, W}) && src_mask.sizes() == src_gt.sizes() &&
                  ref_mask.numel() == B * H * W,
              "FusedGeoLoss: depth ", depth.sizes(), ", projections ", ref_proj.sizes(), " and ", src_projs.sizes(),
              ", source maps ", src_gt.sizes(), " and ", src_mask.sizes(), ", reference mask ", ref_mask.sizes());
  return GeoLossFunction::apply(depth, ref_proj, src_projs, src_gt, src_mask, ref_mask, tau_pixels, tau_depth, gamma,
                                pixel_set == GeoPixelSet::kIntersection);
}

}  // namespace wtmvs::model
