#include "fusion/occlusion_fill.h"

#include <algorithm>
#include <cmath>

#include "colmap_bridge/errors.h"
#include "fusion/view_transform.h"

namespace wtmvs::fusion {

void OcclusionFillOptions::Check() const {
  bridge::CheckOption(max_gap > 0 && max_gap <= 1, "occlusion fill max_gap must be in (0, 1]");
  bridge::CheckOption(max_relative_depth_error > 0, "occlusion fill max_relative_depth_error must be > 0");
  bridge::CheckOption(min_run >= 1, "occlusion fill min_run must be >= 1");
}

namespace {

// The reference's epipole with a source: the source's centre in reference
// pixels, homogeneous (z ~ 0: at infinity, a sideways baseline).
Eigen::Vector3d Epipole(const bridge::MvsCamera& reference, const bridge::MvsCamera& source) {
  return reference.K * (reference.R * source.Center() + reference.t);
}

// The unit direction of the epipolar line through pixel (c, r); zero at the epipole.
Eigen::Vector2d EpipolarDirection(const Eigen::Vector3d& epipole, double c, double r) {
  const Eigen::Vector2d d(c * epipole.z() - epipole.x(), r * epipole.z() - epipole.y());
  const double n = d.norm();
  return n > 1e-9 ? Eigen::Vector2d(d / n) : Eigen::Vector2d::Zero();
}

// Walking from (c, r) along `step` (a unit vector), at most max_steps pixels:
// the depth (> 0) of the first kept pixel that begins a run of min_run kept
// pixels along the walk (isolated kept pixels, e.g. the filter's stray
// survivors on a dark background, anchor nothing), 0 when the walk leaves
// the map before such a run is complete, -1 when it ends inside the map without meeting one.
double NearestKeptDepth(const bridge::Mat& filtered, int c, int r, const Eigen::Vector2d& step, int max_steps,
                        int min_run) {
  int last_c = c, last_r = r;
  double run_depth = 0;
  int run = 0;
  for (int k = 1; k <= max_steps + min_run - 1; ++k) {
    const int qc = static_cast<int>(std::lround(c + k * step.x()));
    const int qr = static_cast<int>(std::lround(r + k * step.y()));
    if (qc == last_c && qr == last_r) continue;
    last_c = qc;
    last_r = qr;
    if (qc < 0 || qr < 0 || qc >= filtered.width || qr >= filtered.height) return 0;
    const float d = filtered.At(qr, qc);
    if (!(d > 0)) {
      run = 0;
      if (k >= max_steps) return -1;
      continue;
    }
    if (run == 0) {
      if (k > max_steps) return -1;
      run_depth = d;
    }
    if (++run >= min_run) return run_depth;
  }
  return -1;
}

// Where pixel (c, r) at depth d falls in each source.
enum class Seen { kOutside, kAllowed, kRuledOut };

Seen CheckInSource(const ViewTransform& to_source, const bridge::Mat& source_depth, int c, int r, double d,
                   double max_relative_depth_error) {
  ViewTransform::Hit hit;  // behind the source camera or outside its image: outside
  if (!to_source.NearestPixel(c, r, d, source_depth.width, source_depth.height, &hit)) return Seen::kOutside;
  const double ds = source_depth.At(hit.row, hit.col);
  // No depth there: nothing says the point is hidden; beyond it: the source sees through it.
  if (!(ds > 0) || ds > hit.depth * (1 + max_relative_depth_error)) return Seen::kRuledOut;
  return Seen::kAllowed;
}

}  // namespace

bridge::Mat FillOccludedPixels(const bridge::Mat& filtered, size_t ref, const std::vector<DepthView>& views,
                               const std::vector<size_t>& sources, const OcclusionFillOptions& options,
                               size_t* num_filled) {
  options.Check();
  const bridge::MvsCamera& camera = views.at(ref).camera;
  if (filtered.width != camera.width || filtered.height != camera.height) {
    throw std::invalid_argument("FillOccludedPixels: camera size does not match the depth map");
  }
  std::vector<ViewTransform> to_source;
  std::vector<Eigen::Vector3d> epipoles;
  for (size_t s : sources) {
    to_source.push_back(MakeViewTransform(camera, views.at(s).camera));
    epipoles.push_back(Epipole(camera, views[s].camera));
  }
  const int max_steps =
      std::max(1, static_cast<int>(std::lround(options.max_gap * std::max(filtered.width, filtered.height))));
  bridge::Mat out = filtered;
  size_t filled = 0;
  for (int r = 0; r < filtered.height; ++r) {
    for (int c = 0; c < filtered.width; ++c) {
      if (filtered.At(r, c) > 0) continue;
      for (const Eigen::Vector3d& epipole : epipoles) {
        const Eigen::Vector2d dir = EpipolarDirection(epipole, c, r);
        if (dir.isZero()) continue;
        const double a = NearestKeptDepth(filtered, c, r, dir, max_steps, options.min_run);
        const double b = NearestKeptDepth(filtered, c, r, -dir, max_steps, options.min_run);
        if (a < 0 || b < 0 || (a == 0 && b == 0)) continue;  // not bounded on both sides
        const bool at_border = a == 0 || b == 0;
        const double d = std::max(a, b);
        bool ok = true;
        for (size_t k = 0; k < sources.size() && ok; ++k) {
          const Seen seen =
              CheckInSource(to_source[k], *views[sources[k]].depth, c, r, d, options.max_relative_depth_error);
          ok = seen == Seen::kOutside || (!at_border && seen == Seen::kAllowed);
        }
        if (!ok) continue;
        out.At(r, c) = static_cast<float>(d);
        ++filled;
        break;
      }
    }
  }
  if (num_filled) *num_filled = filled;
  return out;
}

}  // namespace wtmvs::fusion
