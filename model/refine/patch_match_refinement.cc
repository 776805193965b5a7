#include "model/refine/patch_match_refinement.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>

#include <ATen/Parallel.h>

#include "colmap_bridge/errors.h"
#include "fusion/normals.h"
#include "model/functional/parallel_chunks.h"
#include "model/refine/counter_hash.h"
#include "model/refine/planar_fill.h"
#include "model/refine/window_cost.h"

namespace wtmvs::model {

namespace {

constexpr int kMaxSources = 32;

// A set of a reference's sources, bit k for source k.
using SourceMask = uint32_t;
constexpr SourceMask kAllSources = ~SourceMask{0};

// The reference's windows: mean and standard deviation per pixel (borders clamped).
struct ReferenceWindows {
  std::vector<float> mean, stddev;
};

ReferenceWindows ComputeReferenceWindows(const GreyView& ref, const WindowLayout& layout) {
  const int W = ref.width, H = ref.height;
  ReferenceWindows win;
  win.mean.assign(static_cast<size_t>(W) * H, 0.f);
  win.stddev.assign(static_cast<size_t>(W) * H, 0.f);
  at::parallel_for(0, H, 1, [&](int64_t begin, int64_t end) {
    for (int r = static_cast<int>(begin); r < end; ++r) {
      for (int c = 0; c < W; ++c) {
        double sum = 0, sum2 = 0;
        for (int k = 0; k < layout.num_taps; ++k) {
          const int rr = std::clamp(r + static_cast<int>(layout.dy[k]), 0, H - 1);
          const float v = ref.grey[static_cast<size_t>(rr) * W + std::clamp(c + static_cast<int>(layout.dx[k]), 0, W - 1)];
          sum += v;
          sum2 += static_cast<double>(v) * v;
        }
        const double mean = sum / layout.num_taps;
        win.mean[static_cast<size_t>(r) * W + c] = static_cast<float>(mean);
        win.stddev[static_cast<size_t>(r) * W + c] =
            static_cast<float>(std::sqrt(std::max(0.0, sum2 / layout.num_taps - mean * mean)));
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
  GreyImage image;            // its quads point into `quads`
  std::vector<float> quads;   // BilinearQuads of the image
};

// The round trip of a reference pixel through one source's depth map: to
// the map by x_s ~ d F p + f (p = (c, r, 1), d its depth), back by
// x_r ~ d_s B q - g (q = (u, v, 1) in the map, d_s the map's depth there).
struct SourceDepthProjection {
  Eigen::Matrix3d F, B;
  Eigen::Vector3d f, g;
  const bridge::Mat* depth = nullptr;
};

// Reference pixels from (c, r) to its round trip through the source's depth
// at the plane's depth d; `max_error` where the map has no depth there.
double RoundTripError(const SourceDepthProjection& p, double c, double r, double d, double max_error) {
  const Eigen::Vector3d x = d * (p.F * Eigen::Vector3d(c, r, 1.0)) + p.f;
  if (!(x.z() > 0)) return max_error;
  const double u = x.x() / x.z(), v = x.y() / x.z();
  const int iu = static_cast<int>(std::lround(u)), iv = static_cast<int>(std::lround(v));
  if (!(u > -0.5 && v > -0.5) || iu >= p.depth->width || iv >= p.depth->height) return max_error;
  const double d_s = p.depth->At(iv, iu);
  if (!(d_s > 0)) return max_error;
  const Eigen::Vector3d back = d_s * (p.B * Eigen::Vector3d(u, v, 1.0)) - p.g;
  if (!(back.z() > 0)) return max_error;
  const double du = back.x() / back.z() - c, dv = back.y() / back.z() - r;
  const double e = std::sqrt(du * du + dv * dv);  // std::hypot is 5 % of the geometric pass
  return std::min(e, max_error);
}

// A reference window as WindowCost takes it: normalised taps and, with
// bilateral weights, the weights and their sum.
struct ReferenceWindow {
  std::vector<float> taps, weights;
  float total_weight = 0;
};

class PlaneScorer {
 public:
  PlaneScorer(const GreyView& ref, const std::vector<GreyView>& sources, const RefineOptions& options,
              const std::vector<fusion::DepthView>& source_depths)
      : ref_(ref),
        options_(options),
        layout_(options.window_radius, options.window_step),
        windows_(ComputeReferenceWindows(ref, layout_)) {
    K_inv_ = ref.camera.K.inverse();
    // The pose of a source camera relative to the reference's: X_s = R_rel X_r + t_rel.
    auto relative = [&](const bridge::MvsCamera& s) {
      const Eigen::Matrix3d R = s.R * ref.camera.R.transpose();
      return std::pair<Eigen::Matrix3d, Eigen::Vector3d>(R, s.t - R * ref.camera.t);
    };
    for (const GreyView& s : sources) {
      const auto [R_rel, t_rel] = relative(s.camera);
      projections_.push_back({s.camera.K * R_rel * K_inv_, s.camera.K * t_rel, {s.grey.data(), s.width, s.height},
                              BilinearQuads(s.grey.data(), s.width, s.height)});
    }
    for (SourceProjection& p : projections_) p.image.quads = p.quads.data();
    for (const fusion::DepthView& v : source_depths) {
      const auto [R_rel, t_rel] = relative(v.camera);
      const Eigen::Matrix3d back = ref.camera.K * R_rel.transpose();
      depth_projections_.push_back(
          {v.camera.K * R_rel * K_inv_, back * v.camera.K.inverse(), v.camera.K * t_rel, back * t_rel, v.depth});
    }
    num_best_ = std::min<int>(options.num_best_sources, static_cast<int>(projections_.size()));
    min_var_ = static_cast<float>(options.min_texture_stddev * options.min_texture_stddev);
  }

  Eigen::Vector3d Ray(int r, int c) const { return K_inv_ * Eigen::Vector3d(c, r, 1.0); }
  bool Textured(int r, int c) const {
    return windows_.stddev[Index(r, c)] >= options_.min_texture_stddev && windows_.stddev[Index(r, c)] > 0;
  }
  int WindowReach() const { return layout_.reach; }
  const ReferenceWindows& Windows() const { return windows_; }
  const Eigen::Matrix3d& KInv() const { return K_inv_; }

  // The reference's window at a textured pixel (r, c), as WindowCost takes
  // it (zero mean, unit variance; borders clamped) into `window`; with
  // bilateral weights (options.bilateral_sigma_color > 0) the taps are
  // weighted by their grey-level difference to the centre and their
  // distance (sigma: the window radius), as COLMAP's bilateral NCC.
  void ReferenceTaps(int r, int c, ReferenceWindow* window) const {
    const size_t i = Index(r, c);
    float* taps = window->taps.data();
    if (!(options_.bilateral_sigma_color > 0)) {
      const float mean = windows_.mean[i], inv_stddev = 1.f / windows_.stddev[i];
      for (int k = 0; k < layout_.num_padded; ++k) taps[k] = layout_.weight[k] * (Grey(r, c, k) - mean) * inv_stddev;
      return;
    }
    float* w = window->weights.data();
    const float centre = ref_.grey[i];
    const float color = static_cast<float>(-0.5 / (options_.bilateral_sigma_color * options_.bilateral_sigma_color));
    const float spatial = static_cast<float>(-0.5 / (options_.window_radius * options_.window_radius));
    double sum_w = 0, sum = 0, sum2 = 0;
    for (int k = 0; k < layout_.num_padded; ++k) {
      const float g = taps[k] = Grey(r, c, k), dg = g - centre;  // the raw grey level until normalised below
      const float d2 = layout_.dx[k] * layout_.dx[k] + layout_.dy[k] * layout_.dy[k];
      w[k] = layout_.weight[k] * std::exp(color * dg * dg + spatial * d2);
      sum_w += w[k];
      sum += w[k] * g;
      sum2 += static_cast<double>(w[k]) * g * g;
    }
    const double mean = sum / sum_w;
    const double stddev = std::sqrt(std::max(sum2 / sum_w - mean * mean, 1e-12));
    for (int k = 0; k < layout_.num_padded; ++k) taps[k] = static_cast<float>(w[k] * (taps[k] - mean) / stddev);
    window->total_weight = static_cast<float>(sum_w);
  }

  // The per-thread buffer of ReferenceTaps.
  ReferenceWindow NewReferenceWindow() const {
    ReferenceWindow w;
    w.taps.assign(layout_.num_padded, 0.f);
    if (options_.bilateral_sigma_color > 0) w.weights.assign(layout_.num_padded, 0.f);
    return w;
  }

  // The cost of the plane (depth at this pixel, normal) at pixel (r, c) whose
  // reference window is `window` (ReferenceTaps). Where the true cost is at
  // least `cutoff` the result may be any value from `cutoff` to the true cost
  // (a caller keeping only costs below `cutoff` sees no difference).
  // `sources`: the sources scored (the photometric sweeps' per-pixel choice,
  // RefineOptions::pixel_sources; at least num_best_sources of them).
  float Cost(const ReferenceWindow& window, int r, int c, double depth, const Eigen::Vector3d& normal,
             float cutoff = std::numeric_limits<float>::infinity(), SourceMask sources = kAllSources) const {
    Eigen::Vector3d m;
    if (!PlaneVector(r, c, depth, normal, &m)) return kNoMatchCost;
    if (!depth_projections_.empty() && options_.bound_geometric_costs && sources == kAllSources) {
      return BoundedGeometricCost(window, r, c, depth, m, cutoff);
    }
    std::array<float, kMaxSources> costs;
    int num = 0;
    for (int k = 0; k < static_cast<int>(projections_.size()); ++k) {
      if (!(sources >> k & 1)) continue;
      costs[num] = SourceWindowCost(window, projections_[k], m, r, c);
      if (!depth_projections_.empty()) costs[num] += GeometricTerm(k, r, c, depth);
      ++num;
    }
    const int best = std::min(num_best_, num);
    std::partial_sort(costs.begin(), costs.begin() + best, costs.begin() + num);
    return MeanOfFirst(costs.data(), best);
  }

  // The plane's Cost in the `count` sources whose windows match it best at
  // pixel (r, c), those sources in *sources (ties to the lower index; all of
  // them where count is 0 or at least the number of sources). Without a
  // geometric term the windows scored to choose them are the cost's.
  float CostInBestSources(const ReferenceWindow& window, int r, int c, double depth, const Eigen::Vector3d& normal,
                          int count, SourceMask* sources) const {
    *sources = kAllSources;
    const int num = static_cast<int>(projections_.size());
    Eigen::Vector3d m;
    if (count <= 0 || count >= num || !PlaneVector(r, c, depth, normal, &m)) return Cost(window, r, c, depth, normal);
    std::array<std::pair<float, int>, kMaxSources> costs;
    for (int k = 0; k < num; ++k) costs[k] = {SourceWindowCost(window, projections_[k], m, r, c), k};
    std::partial_sort(costs.begin(), costs.begin() + count, costs.begin() + num);
    *sources = 0;
    std::array<float, kMaxSources> best;  // ascending, as Cost sorts the chosen sources' costs
    for (int k = 0; k < count; ++k) {
      *sources |= SourceMask{1} << costs[k].second;
      best[k] = costs[k].first;
    }
    if (!depth_projections_.empty()) {
      return Cost(window, r, c, depth, normal, std::numeric_limits<float>::infinity(), *sources);
    }
    return MeanOfFirst(best.data(), std::min(num_best_, count));
  }

 private:
  size_t Index(int r, int c) const { return static_cast<size_t>(r) * ref_.width + c; }

  // The plane (depth at pixel (r, c), normal) as its homographies take it,
  // m = K_r^-T n / (n . X), into *m; false where the depth is not positive or
  // the plane does not face the camera.
  bool PlaneVector(int r, int c, double depth, const Eigen::Vector3d& normal, Eigen::Vector3d* m) const {
    const double n_dot_x = depth * normal.dot(Ray(r, c));
    if (!(depth > 0) || !(n_dot_x < 0)) return false;
    *m = K_inv_.transpose() * normal / n_dot_x;
    return true;
  }

  // 1 - NCC of the window in source `p` through the plane's homography (m: the plane as Cost computes it).
  float SourceWindowCost(const ReferenceWindow& window, const SourceProjection& p, const Eigen::Vector3d& m, int r,
                         int c) const {
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> H = p.A + p.b * m.transpose();
    return WindowCost(layout_, window.taps.data(), p.image, H.data(), c, r, min_var_,
                      window.weights.empty() ? nullptr : window.weights.data(), window.total_weight);
  }

  // Source k's geometric term: geometric_weight x its capped round-trip error.
  float GeometricTerm(int k, int r, int c, double depth) const {
    return static_cast<float>(options_.geometric_weight *
                              RoundTripError(depth_projections_[k], c, r, depth, options_.geometric_max_error));
  }

  // The mean of values[0, n), summed in this order (a cost's own arithmetic).
  static float MeanOfFirst(const float* values, int n) {
    float sum = 0;
    for (int k = 0; k < n; ++k) sum += values[k];
    return sum / n;
  }

  // The geometric pass's cost, bitwise the same as scoring every source:
  // a source's cost is its 1 - NCC (>= 0) plus its geometric term, so the
  // term alone bounds it from below. Windows are scored in the order of
  // their bounds, and no further window once the best num_best_ costs are
  // known to be no more than any later bound (an occluded or inconsistent
  // source, at the capped error, is then never matched), or once even the
  // bounds put the plane at `cutoff` or above.
  float BoundedGeometricCost(const ReferenceWindow& window, int r, int c, double depth, const Eigen::Vector3d& m,
                             float cutoff) const {
    const int num = static_cast<int>(projections_.size());
    std::array<float, kMaxSources> bound;
    std::array<int, kMaxSources> order;
    for (int k = 0; k < num; ++k) {
      bound[k] = GeometricTerm(k, r, c, depth);
      order[k] = k;
    }
    std::sort(order.begin(), order.begin() + num, [&](int a, int b) { return bound[a] < bound[b]; });
    std::array<float, kMaxSources> best;  // the smallest costs scored so far, ascending (num_best_ of them at most)
    int num_scored = 0;
    for (int j = 0; j < num; ++j) {
      const float next = bound[order[j]];  // no source from j on costs less
      if (num_scored == num_best_ && best[num_best_ - 1] <= next) break;
      if (cutoff < std::numeric_limits<float>::infinity()) {
        // The smallest num_best_ of the scored costs and the later bounds, ascending.
        std::array<float, kMaxSources> least;
        int a = 0, b = j;
        for (int k = 0; k < num_best_; ++k) {
          least[k] = (a < num_scored && (b >= num || best[a] <= bound[order[b]])) ? best[a++] : bound[order[b++]];
        }
        const float lower = MeanOfFirst(least.data(), num_best_);
        if (lower >= cutoff) return lower;
      }
      float cost = SourceWindowCost(window, projections_[order[j]], m, r, c);
      cost += next;
      int k = std::min(num_scored, num_best_ - 1);
      if (num_scored == num_best_ && !(cost < best[k])) continue;
      for (; k > 0 && best[k - 1] > cost; --k) best[k] = best[k - 1];
      best[k] = cost;
      num_scored = std::min(num_scored + 1, num_best_);
    }
    return MeanOfFirst(best.data(), num_best_);
  }

  // The reference's grey level at tap k of the window at (r, c), borders clamped.
  float Grey(int r, int c, int k) const {
    const int rr = std::clamp(r + static_cast<int>(layout_.dy[k]), 0, ref_.height - 1);
    const int cc = std::clamp(c + static_cast<int>(layout_.dx[k]), 0, ref_.width - 1);
    return ref_.grey[static_cast<size_t>(rr) * ref_.width + cc];
  }

  const GreyView& ref_;
  const RefineOptions& options_;
  WindowLayout layout_;
  ReferenceWindows windows_;
  Eigen::Matrix3d K_inv_;
  std::vector<SourceProjection> projections_;
  std::vector<SourceDepthProjection> depth_projections_;  // empty: no geometric term
  int num_best_ = 1;
  float min_var_ = 0;
};

// Two depths of one normal's plane at a pixel closer than this share of the
// depth are the same plane (a plane handed to a neighbour and back comes
// back within a few ulps).
constexpr double kSamePlaneDepth = 1e-12;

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
  // The half-sweep that last changed a pixel's plane (-1: none yet).
  std::vector<int> changed_at;
  // The sources its planes are scored in (RefineOptions::pixel_sources).
  std::vector<SourceMask> sources;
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
  planes.cost.assign(planes.depth.size(), kNoMatchCost);
  planes.lower.assign(planes.depth.size(), static_cast<float>(0.5 * depth_min));
  planes.upper.assign(planes.depth.size(), static_cast<float>(2.0 * depth_max));
  planes.changed_at.assign(planes.depth.size(), -1);
  planes.sources.assign(planes.depth.size(), kAllSources);
  at::parallel_for(0, H, 1, [&](int64_t begin, int64_t end) {
    ReferenceWindow window = scorer.NewReferenceWindow();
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
          planes.depth[i] = depth_min + (depth_max - depth_min) * CounterUniform(options.seed, i, 0, 0);
          planes.normal[i] = FacingCamera(-ray, ray);
        }
        if (!scorer.Textured(r, c)) continue;
        scorer.ReferenceTaps(r, c, &window);
        planes.cost[i] = scorer.CostInBestSources(window, r, c, planes.depth[i], planes.normal[i],
                                                  options.pixel_sources, &planes.sources[i]);
      }
    }
  });
  return planes;
}

// A random perturbation of `n` by up to `max_deg` degrees, facing the camera.
Eigen::Vector3d PerturbNormal(const Eigen::Vector3d& n, const Eigen::Vector3d& ray, double max_deg, uint64_t seed,
                              uint64_t i, uint64_t salt) {
  const Eigen::Vector3d w(2 * CounterUniform(seed, i, salt, 1) - 1, 2 * CounterUniform(seed, i, salt, 2) - 1,
                          2 * CounterUniform(seed, i, salt, 3) - 1);
  const Eigen::Vector3d perturbed = (n + std::tan(max_deg * M_PI / 180.0) * w).normalized();
  return perturbed.dot(ray) < 0 ? perturbed : n;
}

// One half-sweep: every pixel of one colour of the checkerboard tries its
// neighbours' planes (the other colour, so no pixel reads what is written),
// then perturbations of its own. A neighbour whose plane has not changed
// since the pixel's previous half-sweep is not tried again: its cost is what
// it was then, no lower than the pixel's best since (the result is the same,
// the work is not).
void Sweep(int iteration, int colour, const GreyView& ref, const PlaneScorer& scorer, double depth_min,
           double depth_max, const RefineOptions& options, Planes* planes) {
  const int W = ref.width, H = ref.height;
  static const int kOffsets[8][2] = {{0, -1}, {0, 1}, {-1, 0}, {1, 0}, {0, -5}, {0, 5}, {-5, 0}, {5, 0}};
  const double depth_scale = options.depth_perturbation * std::pow(0.5, iteration);
  const double normal_scale = options.normal_perturbation_deg * std::pow(0.5, iteration);
  const int half_sweep = 2 * iteration + colour;
  // Neighbours (the other colour) changed before this are unchanged since the pixel's last visit.
  const int unchanged_before = half_sweep >= 2 ? half_sweep - 1 : -1;
  // Rows in chunks dealt in turn: untextured rows (sky, a black backdrop) are
  // skipped, so their cost is far from uniform down the image.
  ParallelForChunks(H, [&](int64_t, int64_t begin, int64_t end) {
    ReferenceWindow window = scorer.NewReferenceWindow();
    for (int r = static_cast<int>(begin); r < end; ++r) {
      for (int c = (r + colour) & 1; c < W; c += 2) {
        if (!scorer.Textured(r, c)) continue;
        scorer.ReferenceTaps(r, c, &window);
        const size_t i = static_cast<size_t>(r) * W + c;
        const Eigen::Vector3d ray = scorer.Ray(r, c);
        double best_depth = planes->depth[i];
        Eigen::Vector3d best_normal = planes->normal[i];
        float best_cost = planes->cost[i];
        const double lo = planes->lower[i], hi = planes->upper[i];
        // The planes tried at this visit (the pixel's own first): a
        // neighbour's plane that is one of them (the same normal, the same
        // depth at this pixel to rounding) cannot cost less, and is skipped.
        std::array<std::pair<double, const Eigen::Vector3d*>, 9> tried;
        int num_tried = 0;
        tried[num_tried++] = {best_depth, &planes->normal[i]};
        auto tried_before = [&](double depth, const Eigen::Vector3d& normal) {
          for (int k = 0; k < num_tried; ++k) {
            if (*tried[k].second == normal && std::abs(depth - tried[k].first) <= kSamePlaneDepth * depth) return true;
          }
          return false;
        };
        auto consider = [&](double depth, const Eigen::Vector3d& normal) {
          if (!(depth >= lo && depth <= hi)) return;
          const float cost = scorer.Cost(window, r, c, depth, normal, best_cost, planes->sources[i]);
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
          if (planes->cost[j] >= kNoMatchCost || planes->changed_at[j] < unchanged_before) continue;
          // The neighbour's plane, at this pixel's ray.
          const Eigen::Vector3d& n = planes->normal[j];
          const double n_dot_ray = n.dot(ray);
          if (!(n_dot_ray < -1e-9)) continue;
          const double depth = planes->depth[j] * n.dot(scorer.Ray(rr, cc)) / n_dot_ray;
          if (tried_before(depth, n)) continue;
          tried[num_tried++] = {depth, &n};
          consider(depth, n);
        }
        const uint64_t salt = static_cast<uint64_t>(iteration) * 2 + colour + 1;
        const double depth = best_depth;
        const Eigen::Vector3d normal = best_normal;
        const double shifted = depth * (1 + depth_scale * (2 * CounterUniform(options.seed, i, salt, 4) - 1));
        consider(shifted, normal);
        consider(depth, PerturbNormal(normal, ray, normal_scale, options.seed, i, salt * 8));
        consider(shifted, PerturbNormal(normal, ray, normal_scale, options.seed, i, salt * 8 + 1));
        // A random restart, for pixels no neighbour has a good plane for.
        const Eigen::Vector3d random_normal = FacingCamera(
            Eigen::Vector3d(2 * CounterUniform(options.seed, i, salt, 5) - 1, 2 * CounterUniform(options.seed, i, salt, 6) - 1,
                            -CounterUniform(options.seed, i, salt, 7) - 0.2),
            ray);
        consider(depth_min + (depth_max - depth_min) * CounterUniform(options.seed, i, salt, 8), random_normal);
        if (!(best_cost < planes->cost[i])) continue;
        planes->depth[i] = best_depth;
        planes->normal[i] = best_normal;
        planes->cost[i] = best_cost;
        planes->changed_at[i] = half_sweep;
      }
    }
  });
}

// What the planar fill and the segment planes read of the reference.
PlanarFillInput ReferenceForPlanes(const GreyView& ref, const PlaneScorer& scorer, const Planes& planes) {
  PlanarFillInput input;
  input.width = ref.width;
  input.height = ref.height;
  input.K_inv = scorer.KInv();
  input.window_reach = scorer.WindowReach();
  input.grey = &ref.grey;
  input.window_mean = &scorer.Windows().mean;
  input.window_stddev = &scorer.Windows().stddev;
  input.lower = &planes.lower;
  input.upper = &planes.upper;
  return input;
}

// The planar fill (model/refine/planar_fill.h) of the segments the sweeps
// left unmatched for want of texture.
void FillUntextured(const GreyView& ref, const PlaneScorer& scorer, const RefineOptions& options, Planes* planes) {
  PlanarFillOptions fill;
  fill.max_stddev = options.planar_fill_max_stddev;
  fill.tolerance = options.planar_fill_tolerance;
  fill.matched_cost = static_cast<float>(options.max_cost);
  fill.anchor_max_cost = static_cast<float>(0.6 * options.max_cost);
  fill.seed = options.seed;
  FillUntexturedByPlanes(ReferenceForPlanes(ref, scorer, *planes), fill, &planes->depth, &planes->normal,
                         &planes->cost);
}

// The segment planes (model/refine/planar_fill.h) over the map as it will be
// written: the matched pixels' planes, the start's depth elsewhere. Matched
// pixels take their new planes; the unmatched ones moved are returned
// (RefinedDepth::unmatched_on_plane: the new depth, 0 where not moved).
bridge::Mat SnapToSegmentPlanes(const GreyView& ref, const PlaneScorer& scorer, const bridge::Mat& start,
                                        double depth_min, double depth_max, const RefineOptions& options,
                                        Planes* planes) {
  const size_t n = planes->depth.size();
  std::vector<double> depth(n);
  for (size_t i = 0; i < n; ++i) {
    depth[i] = planes->cost[i] <= options.max_cost ? planes->depth[i] : std::max(0.f, start.data[i]);
  }
  SegmentPlaneOptions snap;
  snap.max_stddev = options.planar_fill_max_stddev;
  snap.tolerance = options.segment_plane_tolerance * (depth_max - depth_min);
  snap.min_share = options.segment_plane_min_share;
  snap.max_change = options.segment_plane_max_change * (depth_max - depth_min);
  snap.curvature_ratio = options.segment_plane_curvature_ratio;
  snap.seed = options.seed;
  std::vector<char> moved(n, 0);
  SnapSegmentsToPlanes(ReferenceForPlanes(ref, scorer, *planes), snap, &depth, &planes->normal, &moved);
  bridge::Mat unmatched_moved(ref.width, ref.height, 1);
  for (size_t i = 0; i < n; ++i) {
    if (!moved[i]) continue;
    if (planes->cost[i] <= options.max_cost) {
      planes->depth[i] = depth[i];
    } else {
      unmatched_moved.data[i] = static_cast<float>(depth[i]);
    }
  }
  return unmatched_moved;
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
                            double depth_max, const RefineOptions& options,
                            const std::vector<fusion::DepthView>& source_depths) {
  options.Check();
  CheckInputs(reference, sources, initial_depth, depth_min, depth_max);
  if (!source_depths.empty() && source_depths.size() != sources.size()) {
    throw std::invalid_argument(bridge::Str("RefineDepthMap: ", source_depths.size(), " source depth maps for ",
                                            sources.size(), " sources"));
  }
  for (const fusion::DepthView& v : source_depths) {
    if (v.depth == nullptr || v.depth->channels != 1 || v.depth->width != v.camera.width ||
        v.depth->height != v.camera.height) {
      throw std::invalid_argument("RefineDepthMap: a source depth map is missing or not at its camera's size");
    }
  }
  if (!confidence.data.empty() && !confidence.SameSize(initial_depth)) {
    throw std::invalid_argument("RefineDepthMap: the confidence must be empty or the initial depth's size");
  }
  const PlaneScorer scorer(reference, sources, options, source_depths);
  Planes planes = InitialPlanes(reference, scorer, initial_depth, confidence, depth_min, depth_max, options);
  for (int iteration = 0; iteration < options.num_iterations; ++iteration) {
    for (int colour = 0; colour < 2; ++colour) {
      Sweep(iteration, colour, reference, scorer, depth_min, depth_max, options, &planes);
    }
  }
  if (options.planar_fill) FillUntextured(reference, scorer, options, &planes);
  RefinedDepth out;
  if (options.segment_planes) {
    out.unmatched_on_plane =
        SnapToSegmentPlanes(reference, scorer, initial_depth, depth_min, depth_max, options, &planes);
  }
  const int W = reference.width, H = reference.height;
  out.depth = bridge::Mat(W, H, 1);
  out.normals = bridge::Mat(W, H, 3);
  out.cost = bridge::Mat(W, H, 1, kNoMatchCost);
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
