// Pixel-to-pixel transforms between two MVS views (colmap_bridge/mvs_camera.h
// convention): reference pixel (c, r) at depth d goes to
// KRKinv (c d, r d, d) + Kt in the other view's homogeneous pixels.
#pragma once

#include <cmath>

#include <Eigen/Dense>

#include "colmap_bridge/mvs_camera.h"

namespace wtmvs::fusion {

struct ViewTransform {
  Eigen::Matrix3d KRKinv;  // K_to R_to R_from^T K_from^-1
  Eigen::Vector3d Kt;      // K_to (t_to - R_to R_from^T t_from)

  // (col, row, depth) in `to` of pixel (c, r) at depth d of `from`.
  Eigen::Vector3d Apply(double c, double r, double d) const { return KRKinv * Eigen::Vector3d(c * d, r * d, d) + Kt; }

  // The nearest pixel of `to`'s width x height map that pixel (c, r) at
  // depth d of `from` falls on, and the point's depth in `to`; false behind
  // `to`'s camera or outside the map.
  struct Hit {
    int col = 0, row = 0;
    double depth = 0;
  };
  bool NearestPixel(double c, double r, double d, int width, int height, Hit* hit) const {
    const Eigen::Vector3d x = Apply(c, r, d);
    if (!(x.z() > 0)) return false;
    hit->col = static_cast<int>(std::lround(x.x() / x.z()));
    hit->row = static_cast<int>(std::lround(x.y() / x.z()));
    hit->depth = x.z();
    return hit->col >= 0 && hit->row >= 0 && hit->col < width && hit->row < height;
  }
};

inline ViewTransform MakeViewTransform(const bridge::MvsCamera& from, const bridge::MvsCamera& to) {
  const Eigen::Matrix3d R = to.R * from.R.transpose();
  return {to.K * R * from.K.inverse(), to.K * (to.t - R * from.t)};
}

}  // namespace wtmvs::fusion
