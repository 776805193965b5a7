#include "model/refine/planar_fill.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "model/refine/counter_hash.h"

namespace wtmvs::model {

namespace {

constexpr int kMinSegmentPixels = 64;  // smaller untextured segments stay as they are
constexpr int kMinAnchors = 24;        // fewer agreeing anchors: no plane
constexpr double kMinAgreeingShare = 0.5;  // of the anchors, and of the segment's boundary near one
constexpr int kRansacIterations = 256;
constexpr float kMaxGreyStep = 0.01f;       // window-mean step between neighbours of one segment
constexpr float kMaxSurfaceGreyStep = 0.03f;  // an anchor's own grey level off the segment's nearby mean
constexpr double kMinCosIncidence = 0.087;  // planes seen within 5 degrees of edge-on are not filled
constexpr int kMaxPlaneSamples = 4096;      // a segment plane's RANSAC scores at most this many of its pixels
// CounterHash streams of the two RANSACs.
constexpr uint64_t kFillStream = 0;
constexpr uint64_t kSegmentPlaneStream = 1;

// Connected (4-neighbour) segments of untextured pixels whose window means
// step by at most kMaxGreyStep; each segment's pixel indices.
std::vector<std::vector<int>> UntexturedSegments(const PlanarFillInput& in, double max_stddev) {
  const int W = in.width, H = in.height;
  const std::vector<float>& mean = *in.window_mean;
  const std::vector<float>& stddev = *in.window_stddev;
  std::vector<char> visited(static_cast<size_t>(W) * H, 0);
  std::vector<std::vector<int>> segments;
  std::vector<int> stack;
  for (int start = 0; start < W * H; ++start) {
    if (visited[start] || !(stddev[start] < max_stddev)) continue;
    std::vector<int> segment;
    visited[start] = 1;
    stack.assign(1, start);
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      segment.push_back(i);
      const int r = i / W, c = i % W;
      const int neighbours[4][2] = {{r - 1, c}, {r + 1, c}, {r, c - 1}, {r, c + 1}};
      for (const auto& n : neighbours) {
        if (n[0] < 0 || n[0] >= H || n[1] < 0 || n[1] >= W) continue;
        const int j = n[0] * W + n[1];
        if (visited[j] || !(stddev[j] < max_stddev) || std::abs(mean[j] - mean[i]) > kMaxGreyStep) continue;
        visited[j] = 1;
        stack.push_back(j);
      }
    }
    if (static_cast<int>(segment.size()) >= kMinSegmentPixels) segments.push_back(std::move(segment));
  }
  return segments;
}

// A matched pixel's 3D point (camera frame) and where it lies in the image.
struct Anchor {
  Eigen::Vector2d pixel;  // (c, r)
  Eigen::Vector3d ray;    // K^-1 (c, r, 1)
  double depth = 0;
};

// The confidently matched pixels of a segment and of a band of
// input.window_reach pixels around it whose own grey level is the segment's
// (within kMaxSurfaceGreyStep of a nearby segment pixel's window mean): on a
// uniform object over a background, the object's rim, not the background.
// `stamp` ([H * W]) marks what was taken for segment `id`.
std::vector<Anchor> SegmentAnchors(const PlanarFillInput& in, const PlanarFillOptions& options,
                                   const std::vector<int>& segment, int id, const std::vector<double>& depth,
                                   const std::vector<float>& cost, std::vector<int>* stamp) {
  const int W = in.width, H = in.height, band = in.window_reach;
  std::vector<Anchor> anchors;
  for (int i : segment) {
    const int r = i / W, c = i % W;
    for (int rr = std::max(0, r - band); rr <= std::min(H - 1, r + band); ++rr) {
      for (int cc = std::max(0, c - band); cc <= std::min(W - 1, c + band); ++cc) {
        const int j = rr * W + cc;
        if ((*stamp)[j] == id || std::abs((*in.grey)[j] - (*in.window_mean)[i]) > kMaxSurfaceGreyStep) continue;
        (*stamp)[j] = id;
        if (!(cost[j] <= options.anchor_max_cost) || !(depth[j] > 0)) continue;
        anchors.push_back({Eigen::Vector2d(cc, rr), in.K_inv * Eigen::Vector3d(cc, rr, 1.0), depth[j]});
      }
    }
  }
  return anchors;
}

// A plane n . X = offset in the camera frame, n a unit vector.
struct Plane {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  double offset = 0;
  // The depth along `ray` (0 where the ray does not meet it in front).
  double DepthAt(const Eigen::Vector3d& ray) const {
    const double denom = n.dot(ray);
    if (std::abs(denom) < 1e-12) return 0;
    const double d = offset / denom;
    return d > 0 ? d : 0;
  }
};

// How far from a plane an anchor may lie and agree with it: a share of its
// depth plus a distance.
struct Tolerance {
  double relative = 0;
  double absolute = 0;
  double At(double depth) const { return relative * depth + absolute; }
};

bool Agrees(const Plane& plane, const Anchor& a, const Tolerance& tolerance) {
  const double d = plane.DepthAt(a.ray);
  return d > 0 && std::abs(d - a.depth) <= tolerance.At(a.depth);
}

int CountAgreeing(const Plane& plane, const std::vector<Anchor>& anchors, const Tolerance& tolerance) {
  int n = 0;
  for (const Anchor& a : anchors) n += Agrees(plane, a, tolerance);
  return n;
}

// Whether the plane is seen at more than 5 degrees from edge-on along `ray`.
bool SeenAtUsableAngle(const Plane& plane, const Eigen::Vector3d& ray) {
  return -plane.n.dot(ray) >= kMinCosIncidence * ray.norm();
}

// The least-squares plane of the anchors that agree with `plane`.
Plane Refit(const Plane& plane, const std::vector<Anchor>& anchors, const Tolerance& tolerance) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int n = 0;
  for (const Anchor& a : anchors) {
    if (Agrees(plane, a, tolerance)) centroid += a.depth * a.ray, ++n;
  }
  if (n < 3) return plane;
  centroid /= n;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Anchor& a : anchors) {
    if (!Agrees(plane, a, tolerance)) continue;
    const Eigen::Vector3d x = a.depth * a.ray - centroid;
    scatter += x * x.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Plane refit;
  refit.n = eig.eigenvectors().col(0).normalized();
  refit.offset = refit.n.dot(centroid);
  return refit;
}

// RANSAC over the anchors' 3D points, then a least-squares refit: the plane
// most anchors agree with (n oriented so that offset < 0: it faces the camera).
Plane BestPlane(const std::vector<Anchor>& anchors, const Tolerance& tolerance, uint64_t seed, uint64_t stream,
                int segment_id) {
  Plane best;
  int best_count = -1;
  const uint64_t n = anchors.size();
  for (int t = 0; t < kRansacIterations; ++t) {
    const Anchor& a = anchors[CounterHash(seed, segment_id, stream, 3 * t) % n];
    const Anchor& b = anchors[CounterHash(seed, segment_id, stream, 3 * t + 1) % n];
    const Anchor& c = anchors[CounterHash(seed, segment_id, stream, 3 * t + 2) % n];
    const Eigen::Vector3d xa = a.depth * a.ray, xb = b.depth * b.ray, xc = c.depth * c.ray;
    const Eigen::Vector3d normal = (xb - xa).cross(xc - xa);
    if (!(normal.norm() > 1e-12)) continue;
    Plane p;
    p.n = normal.normalized();
    p.offset = p.n.dot(xa);
    const int count = CountAgreeing(p, anchors, tolerance);
    if (count > best_count) best_count = count, best = p;
  }
  if (best_count < 3) return Plane();
  const Plane refit = Refit(best, anchors, tolerance);
  if (CountAgreeing(refit, anchors, tolerance) >= best_count) best = refit;
  if (best.offset > 0) best.n = -best.n, best.offset = -best.offset;
  return best;
}

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// The convex hull of `points`, counter-clockwise (Andrew's monotone chain).
std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> points) {
  std::sort(points.begin(), points.end(),
            [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return {};
  std::vector<Eigen::Vector2d> hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && Cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

bool InsideHull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p) {
  if (hull.size() < 3) return false;
  for (size_t i = 0; i < hull.size(); ++i) {
    if (Cross(hull[i], hull[(i + 1) % hull.size()], p) < 0) return false;
  }
  return true;
}

// The share of the segment's boundary pixels (those with a 4-neighbour
// outside it, the image border not counted) that have an agreeing anchor
// within input.window_reach: a plane the segment's outline does not follow
// (a sky over roofs at one height and terrain far behind) is not taken.
double BoundarySupport(const PlanarFillInput& in, const std::vector<int>& segment, int id,
                       const std::vector<Eigen::Vector2d>& agreeing, const std::vector<int>& segment_of,
                       std::vector<int>* agreeing_of) {
  const int W = in.width, H = in.height, band = in.window_reach;
  for (const Eigen::Vector2d& p : agreeing) (*agreeing_of)[static_cast<int>(p.y()) * W + static_cast<int>(p.x())] = id;
  long long boundary = 0, supported = 0;
  for (int i : segment) {
    const int r = i / W, c = i % W;
    const bool is_boundary = (r > 0 && segment_of[i - W] != id) || (r + 1 < H && segment_of[i + W] != id) ||
                             (c > 0 && segment_of[i - 1] != id) || (c + 1 < W && segment_of[i + 1] != id);
    if (!is_boundary) continue;
    ++boundary;
    bool found = false;
    for (int rr = std::max(0, r - band); rr <= std::min(H - 1, r + band) && !found; ++rr) {
      for (int cc = std::max(0, c - band); cc <= std::min(W - 1, c + band) && !found; ++cc) {
        found = (*agreeing_of)[rr * W + cc] == id;
      }
    }
    supported += found;
  }
  return boundary == 0 ? 1.0 : static_cast<double>(supported) / boundary;
}

// Fills the unmatched pixels of one segment inside the hull of the anchors
// that agree with their plane; the number filled.
int FillSegment(const PlanarFillInput& in, const PlanarFillOptions& options, const std::vector<int>& segment,
                const std::vector<Anchor>& anchors, int id, const std::vector<int>& segment_of,
                std::vector<int>* agreeing_of, std::vector<double>* depth,
                std::vector<Eigen::Vector3d>* normal, std::vector<float>* cost) {
  if (static_cast<int>(anchors.size()) < kMinAnchors) return 0;
  const Tolerance tolerance{options.tolerance, 0};
  const Plane plane = BestPlane(anchors, tolerance, options.seed, kFillStream, id);
  if (!(plane.n.squaredNorm() > 0)) return 0;
  std::vector<Eigen::Vector2d> agreeing;
  for (const Anchor& a : anchors) {
    if (Agrees(plane, a, tolerance)) agreeing.push_back(a.pixel);
  }
  if (static_cast<int>(agreeing.size()) < kMinAnchors || agreeing.size() < kMinAgreeingShare * anchors.size()) {
    return 0;
  }
  if (BoundarySupport(in, segment, id, agreeing, segment_of, agreeing_of) < kMinAgreeingShare) return 0;
  const std::vector<Eigen::Vector2d> hull = ConvexHull(std::move(agreeing));
  int filled = 0;
  for (int i : segment) {
    if (!((*cost)[i] > options.matched_cost)) continue;
    const Eigen::Vector2d pixel(i % in.width, i / in.width);
    if (!InsideHull(hull, pixel)) continue;
    const Eigen::Vector3d ray = in.K_inv * Eigen::Vector3d(pixel.x(), pixel.y(), 1.0);
    if (!SeenAtUsableAngle(plane, ray)) continue;
    const double d = plane.DepthAt(ray);
    if (!(d >= (*in.lower)[i] && d <= (*in.upper)[i])) continue;
    (*depth)[i] = d;
    (*normal)[i] = plane.n;
    (*cost)[i] = options.matched_cost;
    ++filled;
  }
  return filled;
}

// Whether the points `near` the plane lie on a curved surface: a
// quadric in inverse depth over the pixel (a plane's inverse depth is linear
// in it) leaves an RMS depth residual below `ratio` times the plane's. On a
// flat face with noise the two are about equal; on a uniform cylinder (a
// pot, a leaf) the quadric takes most of the plane's residual.
bool IsCurved(const Plane& plane, const std::vector<const Anchor*>& near, double ratio) {
  if (near.size() < 12) return false;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const Anchor* a : near) centre += a->pixel;
  centre /= static_cast<double>(near.size());
  const auto terms = [&](const Anchor& a) {
    const Eigen::Vector2d p = (a.pixel - centre) / 100.0;
    Eigen::Matrix<double, 6, 1> q;
    q << 1, p.x(), p.y(), p.x() * p.x(), p.x() * p.y(), p.y() * p.y();
    return q;
  };
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  for (const Anchor* a : near) {
    const Eigen::Matrix<double, 6, 1> q = terms(*a);
    normal += q * q.transpose();
    rhs += q / a->depth;
  }
  const Eigen::Matrix<double, 6, 1> coef = normal.ldlt().solve(rhs);
  double plane_sq = 0, quadric_sq = 0;
  for (const Anchor* a : near) {
    const double inverse = terms(*a).dot(coef);
    const double quadric = inverse > 0 ? 1 / inverse : 0;
    plane_sq += std::pow(plane.DepthAt(a->ray) - a->depth, 2);
    quadric_sq += std::pow(quadric - a->depth, 2);
  }
  return quadric_sq < ratio * ratio * plane_sq;
}

// One segment's plane from its own pixels' depths and the pixels moved onto
// it; the number moved.
int SnapSegment(const PlanarFillInput& in, const SegmentPlaneOptions& options, const std::vector<int>& segment,
                int id, std::vector<double>* depth, std::vector<Eigen::Vector3d>* normal, std::vector<char>* moved) {
  std::vector<Anchor> points;
  for (int i : segment) {
    if (!((*depth)[i] > 0)) continue;
    const Eigen::Vector2d pixel(i % in.width, i / in.width);
    points.push_back({pixel, in.K_inv * Eigen::Vector3d(pixel.x(), pixel.y(), 1.0), (*depth)[i]});
  }
  if (static_cast<int>(points.size()) < kMinAnchors) return 0;
  std::vector<Anchor> sample;  // evenly spaced over the segment's pixels
  const size_t stride = (points.size() + kMaxPlaneSamples - 1) / kMaxPlaneSamples;
  for (size_t k = 0; k < points.size(); k += stride) sample.push_back(points[k]);
  const Tolerance tolerance{0, options.tolerance}, max_change{0, options.max_change};
  Plane plane = BestPlane(sample, tolerance, options.seed, kSegmentPlaneStream, id);
  if (!(plane.n.squaredNorm() > 0)) return 0;
  // The pixels that will move fix the plane: its least squares over all of
  // them, so that noise within max_change averages out.
  plane = Refit(plane, points, max_change);
  if (plane.offset > 0) plane.n = -plane.n, plane.offset = -plane.offset;
  if (CountAgreeing(plane, points, tolerance) < options.min_share * points.size()) return 0;
  std::vector<const Anchor*> near;  // the pixels within max_change: those that may move
  for (const Anchor& p : points) {
    if (Agrees(plane, p, max_change)) near.push_back(&p);
  }
  if (options.curvature_ratio > 0 && IsCurved(plane, near, options.curvature_ratio)) return 0;
  int count = 0;
  for (const Anchor* p : near) {
    if (!SeenAtUsableAngle(plane, p->ray)) continue;
    const int i = static_cast<int>(p->pixel.y()) * in.width + static_cast<int>(p->pixel.x());
    (*depth)[i] = plane.DepthAt(p->ray);
    (*normal)[i] = plane.n;
    if (moved != nullptr) (*moved)[i] = 1;
    ++count;
  }
  return count;
}

void CheckMapSizes(const PlanarFillInput& input, const std::vector<double>& depth,
                   const std::vector<Eigen::Vector3d>& normal, size_t cost_size, const char* caller) {
  const size_t size = static_cast<size_t>(input.width) * input.height;
  for (const std::vector<float>* v : {input.grey, input.window_mean, input.window_stddev}) {
    if (v == nullptr || v->size() != size) throw std::invalid_argument(std::string(caller) + ": an input map's size");
  }
  if (depth.size() != size || normal.size() != size || cost_size != size) {
    throw std::invalid_argument(std::string(caller) + ": a plane map's size");
  }
}

}  // namespace

int FillUntexturedByPlanes(const PlanarFillInput& input, const PlanarFillOptions& options,
                           std::vector<double>* depth, std::vector<Eigen::Vector3d>* normal,
                           std::vector<float>* cost) {
  CheckMapSizes(input, *depth, *normal, cost->size(), "FillUntexturedByPlanes");
  const size_t size = static_cast<size_t>(input.width) * input.height;
  for (const std::vector<float>* v : {input.lower, input.upper}) {
    if (v == nullptr || v->size() != size) throw std::invalid_argument("FillUntexturedByPlanes: a depth band's size");
  }
  const std::vector<std::vector<int>> segments = UntexturedSegments(input, options.max_stddev);
  std::vector<int> stamp(size, -1), segment_of(size, -1), agreeing_of(size, -1);
  for (size_t id = 0; id < segments.size(); ++id) {
    for (int i : segments[id]) segment_of[i] = static_cast<int>(id);
  }
  int filled = 0;
  for (size_t id = 0; id < segments.size(); ++id) {
    // Anchors from the maps as they were before any segment was filled.
    const std::vector<Anchor> anchors =
        SegmentAnchors(input, options, segments[id], static_cast<int>(id), *depth, *cost, &stamp);
    filled += FillSegment(input, options, segments[id], anchors, static_cast<int>(id), segment_of, &agreeing_of, depth,
                          normal, cost);
  }
  return filled;
}

int SnapSegmentsToPlanes(const PlanarFillInput& input, const SegmentPlaneOptions& options,
                         std::vector<double>* depth, std::vector<Eigen::Vector3d>* normal,
                         std::vector<char>* moved) {
  CheckMapSizes(input, *depth, *normal, moved == nullptr ? depth->size() : moved->size(), "SnapSegmentsToPlanes");
  const std::vector<std::vector<int>> segments = UntexturedSegments(input, options.max_stddev);
  int count = 0;
  for (size_t id = 0; id < segments.size(); ++id) {
    count += SnapSegment(input, options, segments[id], static_cast<int>(id), depth, normal, moved);
  }
  return count;
}

}  // namespace wtmvs::model
