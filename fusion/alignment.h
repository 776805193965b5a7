// Similarity alignment of one reconstruction's frame onto another's
// (e.g. an SfM model onto the GT frame) from corresponding camera centres:
// Umeyama's closed form, then re-estimated on the inliers (residual below
// max(3 x median residual, 1e-9 x scale)) until the inlier set is stable.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "colmap_bridge/sparse_model.h"

namespace wtmvs::fusion {

struct Similarity {
  double scale = 1;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const { return scale * R * x + t; }
};

struct AlignmentResult {
  Similarity transform;  // source frame -> target frame
  size_t num_correspondences = 0;
  size_t num_inliers = 0;
  double rms_error = 0;  // over inliers, target units
};

// Needs >= 3 non-collinear correspondences (throws std::invalid_argument).
AlignmentResult AlignPoints(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target);

// Refines `init` (source -> target) by similarity ICP of a point cloud onto
// a target cloud, as Tanks and Temples' evaluation does after its camera
// alignment: pairs are nearest neighbours within max_distance (target
// units), halved down to min_distance over the iterations; each step is
// Umeyama on the pairs. Returns init if too few pairs.
Similarity RefineByIcp(const std::vector<Eigen::Vector3f>& source, const std::vector<Eigen::Vector3f>& target,
                       const Similarity& init, double max_distance, double min_distance, int iterations = 30);

// Aligns `source` onto `target` by the centres of images with equal names.
AlignmentResult AlignModelsByCameraCenters(const bridge::SparseModel& source, const bridge::SparseModel& target);

}  // namespace wtmvs::fusion
