#include "fusion/point_cloud_evaluation.h"

#include <algorithm>
#include <numeric>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/math_utils.h"
#include "fusion/nearest_neighbors.h"

namespace wtmvs::fusion {

void PointCloudEvalOptions::Check() const {
  bridge::CheckOption(tau > 0, "Eval.tau must be > 0");
  bridge::CheckOption(outlier_cap >= tau, "Eval.outlier_cap must be >= Eval.tau");
  bridge::CheckOption(!use_bbox || (bbox_min.array() < bbox_max.array()).all(),
                      "the bounding box needs min < max on every axis");
}

namespace {

std::vector<Eigen::Vector3f> InsideBox(const std::vector<Eigen::Vector3f>& points,
                                       const PointCloudEvalOptions& options) {
  if (!options.use_bbox) return points;
  std::vector<Eigen::Vector3f> inside;
  for (const auto& p : points) {
    const Eigen::Vector3d q = p.cast<double>();
    if ((q.array() >= options.bbox_min.array()).all() && (q.array() <= options.bbox_max.array()).all()) {
      inside.push_back(p);
    }
  }
  return inside;
}

// Capped mean and median, and the share within tau.
void Summarize(std::vector<double> d, const PointCloudEvalOptions& options, double* mean, double* median,
               double* within) {
  if (d.empty()) {
    *mean = *median = options.outlier_cap;
    *within = 0;
    return;
  }
  size_t close = 0;
  const size_t n = d.size();
  for (double& x : d) {
    close += x <= options.tau;
    x = std::min(x, options.outlier_cap);
  }
  *mean = std::accumulate(d.begin(), d.end(), 0.0) / d.size();
  *median = bridge::Median(std::move(d));
  *within = static_cast<double>(close) / n;
}

}  // namespace

PointCloudScores EvaluatePointCloud(const std::vector<Eigen::Vector3f>& points,
                                    const std::vector<Eigen::Vector3f>& gt_points,
                                    const PointCloudEvalOptions& options) {
  options.Check();
  const std::vector<Eigen::Vector3f> est = InsideBox(points, options), gt = InsideBox(gt_points, options);
  PointCloudScores s;
  s.num_points = est.size();
  s.num_gt_points = gt.size();
  const PointIndex gt_index(gt), est_index(est);
  Summarize(gt_index.NearestDistances(est, options.num_threads), options, &s.accuracy_mean, &s.accuracy_median,
            &s.precision);
  Summarize(est_index.NearestDistances(gt, options.num_threads), options, &s.completeness_mean,
            &s.completeness_median, &s.recall);
  s.overall = 0.5 * (s.accuracy_mean + s.completeness_mean);
  s.fscore = s.precision + s.recall > 0 ? 2 * s.precision * s.recall / (s.precision + s.recall) : 0;
  return s;
}

}  // namespace wtmvs::fusion
