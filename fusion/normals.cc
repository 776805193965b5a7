#include "fusion/normals.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/Core>

#include "colmap_bridge/errors.h"

namespace wtmvs::fusion {

void NormalEstimationOptions::Check() const {
  bridge::CheckOption(max_relative_depth_jump > 0, "max_relative_depth_jump must be > 0");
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

  for (int row = 0; row < h; ++row) {
    for (int col = 0; col < w; ++col) {
      const double d = depth.At(row, col);
      if (!(d > 0)) continue;
      const Eigen::Vector3d c = point(row, col);
      Eigen::Vector3d left = c, right = c, up = c, down = c;
      const bool has_l = usable(row, col - 1, d), has_r = usable(row, col + 1, d);
      const bool has_u = usable(row - 1, col, d), has_d = usable(row + 1, col, d);
      if (has_l) left = point(row, col - 1);
      if (has_r) right = point(row, col + 1);
      if (has_u) up = point(row - 1, col);
      if (has_d) down = point(row + 1, col);
      Eigen::Vector3d dx, dy;
      if (!AxisDifference(c, has_l ? &left : nullptr, has_r ? &right : nullptr, &dx) ||
          !AxisDifference(c, has_u ? &up : nullptr, has_d ? &down : nullptr, &dy)) {
        continue;
      }
      Eigen::Vector3d n = dx.cross(dy);
      const double norm = n.norm();
      if (!(norm > 0) || !std::isfinite(norm)) continue;
      n /= norm;
      if (n.dot(c) > 0) n = -n;  // face the camera
      for (int k = 0; k < 3; ++k) normals.At(row, col, k) = static_cast<float>(n(k));
    }
  }
  return normals;
}

}  // namespace wtmvs::fusion
