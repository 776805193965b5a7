#include "fusion/normals.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/Core>

#include "colmap_bridge/errors.h"

namespace wtmvs::fusion {

void NormalEstimationOptions::Check() const {
  bridge::CheckOption(max_relative_depth_jump > 0, "max_relative_depth_jump must be > 0");
  bridge::CheckOption(fallback_radius >= 1, "fallback_radius must be >= 1");
}

namespace {

// Difference vector along one axis, or false if no usable neighbour.
bool AxisDifference(const Eigen::Vector3d& center, const Eigen::Vector3d* prev,
                    const Eigen::Vector3d* next, Eigen::Vector3d* diff) {
  if (prev && next) {
    *diff = *next - *prev;
  } else if (next) {
    *diff = *next - center;
  } else if (prev) {
    *diff = center - *prev;
  } else {
    return false;
  }
  return true;
}

}  // namespace

bridge::Mat NormalsFromDepth(const bridge::Mat& depth, const bridge::MvsCamera& camera,
                             const NormalEstimationOptions& options) {
  options.Check();
  if (depth.width != camera.width || depth.height != camera.height) {
    throw std::invalid_argument("NormalsFromDepth: camera size does not match the depth map");
  }
  const int w = depth.width, h = depth.height;
  const double fx = camera.K(0, 0), fy = camera.K(1, 1), cx = camera.K(0, 2), cy = camera.K(1, 2);
  bridge::Mat normals(w, h, 3, 0.f);

  auto point = [&](int row, int col) {
    const double d = depth.At(row, col);
    return Eigen::Vector3d((col - cx) / fx * d, (row - cy) / fy * d, d);
  };
  auto usable = [&](int row, int col, double center_depth) {
    if (row < 0 || col < 0 || row >= h || col >= w) return false;
    const double d = depth.At(row, col);
    return d > 0 && std::abs(d - center_depth) <= options.max_relative_depth_jump * center_depth;
  };

  // The nearest usable neighbour within `radius` pixels along (dr, dc).
  auto neighbour = [&](int row, int col, int dr, int dc, int radius, double center_depth, Eigen::Vector3d* p) {
    for (int k = 1; k <= radius; ++k) {
      if (usable(row + k * dr, col + k * dc, center_depth)) {
        *p = point(row + k * dr, col + k * dc);
        return true;
      }
    }
    return false;
  };
  // Normal from neighbours within `radius` pixels, or false without a plane.
  auto plane_normal = [&](int row, int col, int radius, Eigen::Vector3d* n) {
    const double d = depth.At(row, col);
    const Eigen::Vector3d c = point(row, col);
    Eigen::Vector3d left, right, up, down;
    const bool has_l = neighbour(row, col, 0, -1, radius, d, &left);
    const bool has_r = neighbour(row, col, 0, 1, radius, d, &right);
    const bool has_u = neighbour(row, col, -1, 0, radius, d, &up);
    const bool has_d = neighbour(row, col, 1, 0, radius, d, &down);
    Eigen::Vector3d dx, dy;
    if (!AxisDifference(c, has_l ? &left : nullptr, has_r ? &right : nullptr, &dx) ||
        !AxisDifference(c, has_u ? &up : nullptr, has_d ? &down : nullptr, &dy)) {
      return false;
    }
    *n = dx.cross(dy);
    const double norm = n->norm();
    if (!(norm > 0) || !std::isfinite(norm)) return false;
    *n /= norm;
    return true;
  };

  for (int row = 0; row < h; ++row) {
    for (int col = 0; col < w; ++col) {
      const double d = depth.At(row, col);
      if (!(d > 0)) continue;
      const Eigen::Vector3d c = point(row, col);
      Eigen::Vector3d n;
      if (!plane_normal(row, col, 1, &n) && !plane_normal(row, col, options.fallback_radius, &n)) {
        n = -c.normalized();  // no plane around the pixel: face the camera along the ray
      }
      if (n.dot(c) > 0) n = -n;  // face the camera
      for (int k = 0; k < 3; ++k) normals.At(row, col, k) = static_cast<float>(n(k));
    }
  }
  return normals;
}

}  // namespace wtmvs::fusion
