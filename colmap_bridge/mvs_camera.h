// A calibrated pinhole view for dense stereo, in COLMAP's MVS convention:
// pixel (row, col) back-projects to depth * K^-1 (col, row, 1) (integer indices
// are pixel centres, no +0.5), depth is camera z, X_cam = R X_world + t.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

#include "colmap_bridge/sparse_model.h"

namespace wtmvs::bridge {

struct MvsCamera {
  int width = 0;
  int height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d Center() const { return -R.transpose() * t; }
  // World point to (col, row, depth).
  Eigen::Vector3d Project(const Eigen::Vector3d& X) const;
  // (col, row, depth) to world point.
  Eigen::Vector3d Unproject(double col, double row, double depth) const;
  // 3x4 projection K [R | t].
  Eigen::Matrix<double, 3, 4> ProjectionMatrix() const;

  // The same view at another image size, with K scaled per axis by
  // new_width / width and new_height / height (cx, cy included, no half-pixel
  // shift), exactly as `colmap stereo_fusion` scales K for maps whose size
  // differs from the image.
  MvsCamera Rescaled(int new_width, int new_height) const;

  // The same view with its image turned a quarter counter-clockwise (as
  // numpy's rot90(image) or torch::rot90(image, 1, {H, W})): height x width,
  // pixel (row, col) of the turned image is (col, width - 1 - row) of this one.
  MvsCamera QuarterTurned() const;
};

// True when the sources lie clearly above or below the reference, not beside
// or in front of it: the baselines, in the reference's camera frame, sum to
// more than twice as much |y| as |x|, and more |y| than |z|, so that epipolar
// lines in the reference image run close to vertical (e.g. a camera rolled 90 deg).
bool BaselinesMostlyVertical(const MvsCamera& reference, const std::vector<const MvsCamera*>& sources);

// Builds the MVS camera of `image`. Accepts any perspective model whose
// distortion parameters are all zero (COLMAP keeps e.g. SIMPLE_RADIAL k=0 as
// is); throws InputError(source, ...) for distorted, fisheye and spherical
// cameras, telling the user to run `colmap image_undistorter`.
MvsCamera MakeMvsCamera(const Camera& camera, const Image& image, const std::string& source);

}  // namespace wtmvs::bridge
