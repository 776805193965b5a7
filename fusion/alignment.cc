#include "fusion/alignment.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <Eigen/Geometry>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/math_utils.h"
#include "fusion/nearest_neighbors.h"

namespace wtmvs::fusion {

namespace {

Similarity Umeyama(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target,
                   const std::vector<size_t>& use) {
  Eigen::Matrix3Xd src(3, use.size()), dst(3, use.size());
  for (size_t i = 0; i < use.size(); ++i) {
    src.col(static_cast<Eigen::Index>(i)) = source[use[i]];
    dst.col(static_cast<Eigen::Index>(i)) = target[use[i]];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, true);
  Similarity s;
  s.scale = T.topLeftCorner<3, 3>().col(0).norm();
  s.R = T.topLeftCorner<3, 3>() / s.scale;
  s.t = T.topRightCorner<3, 1>();
  return s;
}

}  // namespace

AlignmentResult AlignPoints(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target) {
  bridge::CheckOption(source.size() == target.size(), "alignment needs as many source as target points");
  bridge::CheckOption(source.size() >= 3, bridge::Str("alignment needs >= 3 correspondences, got ", source.size()));
  // Non-collinear: the second singular value of the centred points.
  Eigen::Matrix3Xd centred(3, source.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : source) mean += p;
  mean /= static_cast<double>(source.size());
  for (size_t i = 0; i < source.size(); ++i) centred.col(static_cast<Eigen::Index>(i)) = source[i] - mean;
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
  bridge::CheckOption(sv(0) > 0 && sv(1) > 1e-9 * sv(0), "alignment needs non-collinear camera centres");

  std::vector<size_t> inliers(source.size());
  for (size_t i = 0; i < inliers.size(); ++i) inliers[i] = i;
  AlignmentResult result;
  result.num_correspondences = source.size();
  for (int iter = 0; iter < 10; ++iter) {
    result.transform = Umeyama(source, target, inliers);
    std::vector<double> residuals(source.size());
    for (size_t i = 0; i < source.size(); ++i) residuals[i] = (result.transform(source[i]) - target[i]).norm();
    const double threshold = std::max(3 * bridge::Median(residuals), 1e-9 * (sv(0) / std::sqrt(source.size())));
    std::vector<size_t> next;
    for (size_t i = 0; i < source.size(); ++i) {
      if (residuals[i] <= threshold) next.push_back(i);
    }
    if (next.size() < 3 || next == inliers) break;
    inliers = next;
  }
  double sum_sq = 0;
  for (size_t i : inliers) sum_sq += (result.transform(source[i]) - target[i]).squaredNorm();
  result.num_inliers = inliers.size();
  result.rms_error = std::sqrt(sum_sq / inliers.size());
  return result;
}

Similarity RefineByIcp(const std::vector<Eigen::Vector3f>& source, const std::vector<Eigen::Vector3f>& target,
                       const Similarity& init, double max_distance, double min_distance, int iterations) {
  const PointIndex index(target);
  Similarity current = init;
  // At most ~20000 source points per iteration (a fixed stride: deterministic).
  const size_t stride = std::max<size_t>(1, source.size() / 20000);
  double distance = max_distance;
  for (int iter = 0; iter < iterations; ++iter) {
    std::vector<Eigen::Vector3d> src, dst;
    for (size_t i = 0; i < source.size(); i += stride) {
      const Eigen::Vector3d x = current(source[i].cast<double>());
      double d = 0;
      const size_t j = index.Nearest(x.cast<float>(), &d);
      if (d <= distance) {
        src.push_back(source[i].cast<double>());
        dst.push_back(index.point(j).cast<double>());
      }
    }
    if (src.size() < 10) break;
    std::vector<size_t> all(src.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    current = Umeyama(src, dst, all);
    distance = std::max(min_distance, 0.7 * distance);
  }
  return current;
}

AlignmentResult AlignModelsByCameraCenters(const bridge::SparseModel& source, const bridge::SparseModel& target) {
  std::map<std::string, Eigen::Vector3d> target_centres;
  for (const auto& [id, image] : target.images) target_centres[image.name] = image.ProjectionCenter();
  std::vector<Eigen::Vector3d> src, dst;
  for (const auto& [id, image] : source.images) {
    const auto it = target_centres.find(image.name);
    if (it == target_centres.end()) continue;
    src.push_back(image.ProjectionCenter());
    dst.push_back(it->second);
  }
  return AlignPoints(src, dst);
}

}  // namespace wtmvs::fusion
