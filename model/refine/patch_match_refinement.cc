#include "model/refine/patch_match_refinement.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include <ATen/Parallel.h>

#include "colmap_bridge/errors.h"
#include "fusion/normals.h"

namespace wtmvs::model {

namespace {

constexpr float kNoMatch = 2.0f;
constexpr int kMaxSources = 32;

// Deterministic uniform in [0, 1) from a counter (splitmix64).
double Uniform(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull ^ (a * 0xBF58476D1CE4E5B9ull) ^ (b * 0x94D049BB133111EBull) ^
               (c + 0x632BE59BD9B4E019ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

// The reference's windows: mean and standard deviation per pixel (borders clamped).
struct ReferenceWindows {
  std::vector<float> mean, stddev;
};

// Taps of a window of radius `radius` every `step` pixels along each axis.
int NumTaps(int radius, int step) {
  const int per_axis = 2 * (radius / step) + 1;
  return per_axis * per_axis;
}

ReferenceWindows ComputeReferenceWindows(const GreyView& ref, int radius, int step) {
  const int W = ref.width, H = ref.height;
  ReferenceWindows win;
  win.mean.assign(static_cast<size_t>(W) * H, 0.f);
  win.stddev.assign(static_cast<size_t>(W) * H, 0.f);
  const float n = static_cast<float>(NumTaps(radius, step));
  const int reach = radius / step * step;
  at::parallel_for(0, H, 1, [&](int64_t begin, int64_t end) {
    for (int r = static_cast<int>(begin); r < end; ++r) {
      for (int c = 0; c < W; ++c) {
        double sum = 0, sum2 = 0;
        for (int dy = -reach; dy <= reach; dy += step) {
          const int rr = std::clamp(r + dy, 0, H - 1);
          for (int dx = -reach; dx <= reach; dx += step) {
            const float v = ref.grey[static_cast<size_t>(rr) * W + std::clamp(c + dx, 0, W - 1)];
            sum += v;
            sum2 += static_cast<double>(v) * v;
          }
        }
        const double mean = sum / n;
        win.mean[static_cast<size_t>(r) * W + c] = static_cast<float>(mean);
        win.stddev[static_cast<size_t>(r) * W + c] = static_cast<float>(std::sqrt(std::max(0.0, sum2 / n - mean * mean)));
      }
    }
  });
  return win;
}

// What the homography of a plane into one source needs: x_s ~ (A + b m^T) x_r
// with A = K_s R_rel K_r^-1, b = K_s t_rel and m = K_r^-T n / (n . X) for the
// plane n . X = n . X_p through the reference point X_p.
struct SourceProjection {
  Eigen::Matrix3d A;
  Eigen::Vector3d b;
  const GreyView* view = nullptr;
};

float Bilinear(const GreyView& v, float u, float w) {
  const int x0 = static_cast<int>(u), y0 = static_cast<int>(w);
  const int x1 = std::min(x0 + 1, v.width - 1), y1 = std::min(y0 + 1, v.height - 1);
  const float fx = u - x0, fy = w - y0;
  const float* row0 = v.grey.data() + static_cast<size_t>(y0) * v.width;
  const float* row1 = v.grey.data() + static_cast<size_t>(y1) * v.width;
  return (1 - fy) * ((1 - fx) * row0[x0] + fx * row0[x1]) + fy * ((1 - fx) * row1[x0] + fx * row1[x1]);
}

class PlaneScorer {
 public:
  PlaneScorer(const GreyView& ref, const std::vector<GreyView>& sources, const RefineOptions& options)
      : ref_(ref), options_(options), windows_(ComputeReferenceWindows(ref, options.window_radius, options.window_step)) {
    K_inv_ = ref.camera.K.inverse();
    for (const GreyView& s : sources) {
      const Eigen::Matrix3d R_rel = s.camera.R * ref.camera.R.transpose();
      const Eigen::Vector3d t_rel = s.camera.t - R_rel * ref.camera.t;
      projections_.push_back({s.camera.K * R_rel * K_inv_, s.camera.K * t_rel, &s});
    }
    num_best_ = std::min<int>(options.num_best_sources, static_cast<int>(projections_.size()));
    min_var_ = static_cast<float>(options.min_texture_stddev * options.min_texture_stddev);
  }

  Eigen::Vector3d Ray(int r, int c) const { return K_inv_ * Eigen::Vector3d(c, r, 1.0); }
  bool Textured(int r, int c) const {
    return windows_.stddev[Index(r, c)] >= options_.min_texture_stddev && windows_.stddev[Index(r, c)] > 0;
  }

  // The cost of the plane (depth at this pixel, normal) at pixel (r, c).
  float Cost(int r, int c, double depth, const Eigen::Vector3d& normal) const {
    const Eigen::Vector3d ray = Ray(r, c);
    const double n_dot_x = depth * normal.dot(ray);
    if (!(depth > 0) || !(n_dot_x < 0)) return kNoMatch;
    const Eigen::Vector3d m = K_inv_.transpose() * normal / n_dot_x;
    std::array<float, kMaxSources> costs;
    int num = 0;
    for (const SourceProjection& p : projections_) costs[num++] = SourceCost(r, c, p, m);
    std::partial_sort(costs.begin(), costs.begin() + num_best_, costs.begin() + num);
    float sum = 0;
    for (int k = 0; k < num_best_; ++k) sum += costs[k];
    return sum / num_best_;
  }

 private:
  size_t Index(int r, int c) const { return static_cast<size_t>(r) * ref_.width + c; }

  float SourceCost(int r, int c, const SourceProjection& p, const Eigen::Vector3d& m) const {
    const Eigen::Matrix3d H = p.A + p.b * m.transpose();
    const Eigen::Vector3d centre = H * Eigen::Vector3d(c, r, 1.0);
    const GreyView& s = *p.view;
    if (!(centre.z() > 0)) return kNoMatch;
    const double cu = centre.x() / centre.z(), cv = centre.y() / centre.z();
    if (!(cu >= 0 && cu <= s.width - 1 && cv >= 0 && cv <= s.height - 1)) return kNoMatch;
    const int step = options_.window_step, reach = options_.window_radius / step * step;
    const int W = ref_.width, Hh = ref_.height;
    const float max_u = static_cast<float>(s.width - 1), max_v = static_cast<float>(s.height - 1);
    // H (c + dx, r + dy, 1) = centre + dx H.col(0) + dy H.col(1), stepped in float.
    const float h00 = static_cast<float>(H(0, 0)), h10 = static_cast<float>(H(1, 0)), h20 = static_cast<float>(H(2, 0));
    const float h01 = static_cast<float>(H(0, 1)), h11 = static_cast<float>(H(1, 1)), h21 = static_cast<float>(H(2, 1));
    float sum_s = 0, sum_ss = 0, sum_rs = 0;
    const float sx0 = step * h00, sx1 = step * h10, sx2 = step * h20;
    for (int dy = -reach; dy <= reach; dy += step) {
      const int rr = std::clamp(r + dy, 0, Hh - 1);
      const float* ref_row = ref_.grey.data() + static_cast<size_t>(rr) * W;
      float hx = static_cast<float>(centre.x()) + dy * h01 - reach * h00;
      float hy = static_cast<float>(centre.y()) + dy * h11 - reach * h10;
      float hz = static_cast<float>(centre.z()) + dy * h21 - reach * h20;
      for (int dx = -reach; dx <= reach; dx += step, hx += sx0, hy += sx1, hz += sx2) {
        if (!(hz > 0)) return kNoMatch;
        const float inv = 1.f / hz;
        const float sv = Bilinear(s, std::clamp(hx * inv, 0.f, max_u), std::clamp(hy * inv, 0.f, max_v));
        const float rv = ref_row[std::clamp(c + dx, 0, W - 1)];
        sum_s += sv;
        sum_ss += sv * sv;
        sum_rs += rv * sv;
      }
    }
    const double n = NumTaps(options_.window_radius, step);
    const double mean_s = sum_s / n;
    const double var_s = sum_ss / n - mean_s * mean_s;
    if (var_s < min_var_ || var_s <= 0) return kNoMatch;
    const size_t i = Index(r, c);
    const double ncc = (sum_rs / n - windows_.mean[i] * mean_s) / (windows_.stddev[i] * std::sqrt(var_s));
    return static_cast<float>(1.0 - std::clamp(ncc, -1.0, 1.0));
  }

  const GreyView& ref_;
  const RefineOptions& options_;
  ReferenceWindows windows_;
  Eigen::Matrix3d K_inv_;
  std::vector<SourceProjection> projections_;
  int num_best_ = 1;
  float min_var_ = 0;
};

// A unit vector facing the camera along `ray` (n . ray < 0).
Eigen::Vector3d FacingCamera(Eigen::Vector3d n, const Eigen::Vector3d& ray) {
  if (n.dot(ray) > 0) n = -n;
  return n.normalized();
}

// The per-pixel state of the search.
struct Planes {
  std::vector<double> depth;
  std::vector<Eigen::Vector3d> normal;
  std::vector<float> cost;
  // The depths a pixel's plane may take there: the trusted band around the
  // starting depth, or the whole (widened) range.
  std::vector<float> lower, upper;
};

void CheckInputs(const GreyView& reference, const std::vector<GreyView>& sources, const bridge::Mat& initial_depth,
                 double depth_min, double depth_max) {
  if (sources.empty() || static_cast<int>(sources.size()) > kMaxSources) {
    throw std::invalid_argument(bridge::Str("RefineDepthMap: 1 to ", kMaxSources, " sources needed, got ", sources.size()));
  }
  if (initial_depth.width != reference.width || initial_depth.height != reference.height ||
      initial_depth.channels != 1) {
    throw std::invalid_argument("RefineDepthMap: the initial depth must be one channel at the reference's size");
  }
  for (const GreyView* v : {&reference}) {
    if (static_cast<int>(v->grey.size()) != v->width * v->height) throw std::invalid_argument("RefineDepthMap: grey image size");
  }
  for (const GreyView& v : sources) {
    if (static_cast<int>(v.grey.size()) != v.width * v.height || v.width < 2 || v.height < 2) {
      throw std::invalid_argument("RefineDepthMap: source grey image size");
    }
  }
  if (!(depth_min > 0 && depth_max > depth_min)) {
    throw std::invalid_argument(bridge::Str("RefineDepthMap: bad depth range [", depth_min, ", ", depth_max, "]"));
  }
}

// Starting planes: the initial depth (random in the range where it has none)
// with normals from it (fusion/normals.h; facing the camera where it has none).
Planes InitialPlanes(const GreyView& ref, const PlaneScorer& scorer, const bridge::Mat& initial_depth,
                     const bridge::Mat& confidence, double depth_min, double depth_max, const RefineOptions& options) {
  const int W = ref.width, H = ref.height;
  const bridge::Mat normals = fusion::NormalsFromDepth(initial_depth, ref.camera);
  Planes planes;
  planes.depth.resize(static_cast<size_t>(W) * H);
  planes.normal.resize(planes.depth.size());
  planes.cost.assign(planes.depth.size(), kNoMatch);
  planes.lower.assign(planes.depth.size(), static_cast<float>(0.5 * depth_min));
  planes.upper.assign(planes.depth.size(), static_cast<float>(2.0 * depth_max));
  at::parallel_for(0, H, 1, [&](int64_t begin, int64_t end) {
    for (int r = static_cast<int>(begin); r < end; ++r) {
      for (int c = 0; c < W; ++c) {
        const size_t i = static_cast<size_t>(r) * W + c;
        const Eigen::Vector3d ray = scorer.Ray(r, c);
        const float d = initial_depth.At(r, c);
        if (d > 0) {
          planes.depth[i] = d;
          const Eigen::Vector3d n(normals.At(r, c, 0), normals.At(r, c, 1), normals.At(r, c, 2));
          planes.normal[i] = n.squaredNorm() > 0.5 ? FacingCamera(n, ray) : FacingCamera(-ray, ray);
          if (!confidence.data.empty() && confidence.At(r, c) >= options.trust_confidence) {
            planes.lower[i] = static_cast<float>(d * (1 - options.trust_band));
            planes.upper[i] = static_cast<float>(d * (1 + options.trust_band));
          }
        } else {
          planes.depth[i] = depth_min + (depth_max - depth_min) * Uniform(options.seed, i, 0, 0);
          planes.normal[i] = FacingCamera(-ray, ray);
        }
        if (scorer.Textured(r, c)) planes.cost[i] = scorer.Cost(r, c, planes.depth[i], planes.normal[i]);
      }
    }
  });
  return planes;
}

// A random perturbation of `n` by up to `max_deg` degrees, facing the camera.
Eigen::Vector3d PerturbNormal(const Eigen::Vector3d& n, const Eigen::Vector3d& ray, double max_deg, uint64_t seed,
                              uint64_t i, uint64_t salt) {
  const Eigen::Vector3d w(2 * Uniform(seed, i, salt, 1) - 1, 2 * Uniform(seed, i, salt, 2) - 1,
                          2 * Uniform(seed, i, salt, 3) - 1);
  const Eigen::Vector3d perturbed = (n + std::tan(max_deg * M_PI / 180.0) * w).normalized();
  return perturbed.dot(ray) < 0 ? perturbed : n;
}

// One half-sweep: every pixel of one colour of the checkerboard tries its
// neighbours' planes (the other colour, so no pixel reads what is written),
// then perturbations of its own.
void Sweep(int iteration, int colour, const GreyView& ref, const PlaneScorer& scorer, double depth_min,
           double depth_max, const RefineOptions& options, Planes* planes) {
  const int W = ref.width, H = ref.height;
  static const int kOffsets[8][2] = {{0, -1}, {0, 1}, {-1, 0}, {1, 0}, {0, -5}, {0, 5}, {-5, 0}, {5, 0}};
  const double depth_scale = options.depth_perturbation * std::pow(0.5, iteration);
  const double normal_scale = options.normal_perturbation_deg * std::pow(0.5, iteration);
  at::parallel_for(0, H, 1, [&](int64_t begin, int64_t end) {
    for (int r = static_cast<int>(begin); r < end; ++r) {
      for (int c = (r + colour) & 1; c < W; c += 2) {
        if (!scorer.Textured(r, c)) continue;
        const size_t i = static_cast<size_t>(r) * W + c;
        const Eigen::Vector3d ray = scorer.Ray(r, c);
        double best_depth = planes->depth[i];
        Eigen::Vector3d best_normal = planes->normal[i];
        float best_cost = planes->cost[i];
        const double lo = planes->lower[i], hi = planes->upper[i];
        auto consider = [&](double depth, const Eigen::Vector3d& normal) {
          if (!(depth >= lo && depth <= hi)) return;
          const float cost = scorer.Cost(r, c, depth, normal);
          if (cost < best_cost) {
            best_cost = cost;
            best_depth = depth;
            best_normal = normal;
          }
        };
        for (const auto& o : kOffsets) {
          const int rr = r + o[0], cc = c + o[1];
          if (rr < 0 || rr >= H || cc < 0 || cc >= W) continue;
          const size_t j = static_cast<size_t>(rr) * W + cc;
          if (planes->cost[j] >= kNoMatch) continue;
          // The neighbour's plane, at this pixel's ray.
          const Eigen::Vector3d& n = planes->normal[j];
          const double n_dot_ray = n.dot(ray);
          if (!(n_dot_ray < -1e-9)) continue;
          consider(planes->depth[j] * n.dot(scorer.Ray(rr, cc)) / n_dot_ray, n);
        }
        const uint64_t salt = static_cast<uint64_t>(iteration) * 2 + colour + 1;
        const double depth = best_depth;
        const Eigen::Vector3d normal = best_normal;
        const double shifted = depth * (1 + depth_scale * (2 * Uniform(options.seed, i, salt, 4) - 1));
        consider(shifted, normal);
        consider(depth, PerturbNormal(normal, ray, normal_scale, options.seed, i, salt * 8));
        consider(shifted, PerturbNormal(normal, ray, normal_scale, options.seed, i, salt * 8 + 1));
        // A random restart, for pixels no neighbour has a good plane for.
        const Eigen::Vector3d random_normal = FacingCamera(
            Eigen::Vector3d(2 * Uniform(options.seed, i, salt, 5) - 1, 2 * Uniform(options.seed, i, salt, 6) - 1,
                            -Uniform(options.seed, i, salt, 7) - 0.2),
            ray);
        consider(depth_min + (depth_max - depth_min) * Uniform(options.seed, i, salt, 8), random_normal);
        planes->depth[i] = best_depth;
        planes->normal[i] = best_normal;
        planes->cost[i] = best_cost;
      }
    }
  });
}

}  // namespace

std::vector<float> GreyFromPlanarRgb(const std::vector<float>& rgb, int width, int height) {
  const size_t n = static_cast<size_t>(width) * height;
  if (rgb.size() != 3 * n) throw std::invalid_argument("GreyFromPlanarRgb: not a planar RGB image of this size");
  std::vector<float> grey(n);
  for (size_t i = 0; i < n; ++i) grey[i] = (rgb[i] + rgb[n + i] + rgb[2 * n + i]) / 3.f;
  return grey;
}

RefinedDepth RefineDepthMap(const GreyView& reference, const std::vector<GreyView>& sources,
                            const bridge::Mat& initial_depth, const bridge::Mat& confidence, double depth_min,
                            double depth_max, const RefineOptions& options) {
  options.Check();
  CheckInputs(reference, sources, initial_depth, depth_min, depth_max);
  if (!confidence.data.empty() && !confidence.SameSize(initial_depth)) {
    throw std::invalid_argument("RefineDepthMap: the confidence must be empty or the initial depth's size");
  }
  const PlaneScorer scorer(reference, sources, options);
  Planes planes = InitialPlanes(reference, scorer, initial_depth, confidence, depth_min, depth_max, options);
  for (int iteration = 0; iteration < options.num_iterations; ++iteration) {
    for (int colour = 0; colour < 2; ++colour) {
      Sweep(iteration, colour, reference, scorer, depth_min, depth_max, options, &planes);
    }
  }
  const int W = reference.width, H = reference.height;
  RefinedDepth out;
  out.depth = bridge::Mat(W, H, 1);
  out.normals = bridge::Mat(W, H, 3);
  out.cost = bridge::Mat(W, H, 1, kNoMatch);
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      const size_t i = static_cast<size_t>(r) * W + c;
      out.cost.At(r, c) = planes.cost[i];
      if (!(planes.cost[i] <= options.max_cost)) continue;
      out.depth.At(r, c) = static_cast<float>(planes.depth[i]);
      for (int k = 0; k < 3; ++k) out.normals.At(r, c, k) = static_cast<float>(planes.normal[i](k));
    }
  }
  return out;
}

}  // namespace wtmvs::model
