// A reconstructed point cloud against a ground-truth point cloud:
//  - DTU style: accuracy (mean / median distance of reconstructed points to
//    GT) and completeness (GT points to the reconstruction), each distance
//    capped at `outlier_cap`, and their mean ("overall");
//  - Tanks-and-Temples style at threshold tau: precision (share of
//    reconstructed points within tau of GT), recall (share of GT points
//    within tau of the reconstruction) and F-score 2PR / (P + R).
// Only points inside the optional bounding box count.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace wtmvs::fusion {

struct PointCloudEvalOptions {
  double tau = 0.01;          // F-score threshold, scene units (> 0)
  double outlier_cap = 0.05;  // DTU-style cap on distances, scene units (>= tau)
  bool use_bbox = false;
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  int num_threads = -1;

  void Check() const;  // throws std::invalid_argument
};

struct PointCloudScores {
  size_t num_points = 0;     // reconstructed, inside the box
  size_t num_gt_points = 0;  // GT, inside the box
  double accuracy_mean = 0, accuracy_median = 0;
  double completeness_mean = 0, completeness_median = 0;
  double overall = 0;  // (accuracy_mean + completeness_mean) / 2
  double precision = 0, recall = 0, fscore = 0;
};

PointCloudScores EvaluatePointCloud(const std::vector<Eigen::Vector3f>& points,
                                    const std::vector<Eigen::Vector3f>& gt_points,
                                    const PointCloudEvalOptions& options);

}  // namespace wtmvs::fusion
