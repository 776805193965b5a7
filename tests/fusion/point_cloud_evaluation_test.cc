#include "fusion/point_cloud_evaluation.h"

#include <gtest/gtest.h>

namespace wtmvs::fusion {
namespace {

// A 1 x 1 grid of points with spacing 0.01 in the plane z = 0.
std::vector<Eigen::Vector3f> Grid(float z = 0, float x_max = 1.0f) {
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i <= 100 * x_max + 1e-3; ++i) {
    for (int j = 0; j <= 100; ++j) points.emplace_back(0.01f * i, 0.01f * j, z);
  }
  return points;
}

TEST(PointCloudEvaluation, PerfectReconstructionScoresOne) {
  PointCloudEvalOptions options;
  options.tau = 0.005;
  const PointCloudScores s = EvaluatePointCloud(Grid(), Grid(), options);
  EXPECT_EQ(s.num_points, s.num_gt_points);
  EXPECT_NEAR(s.accuracy_mean, 0, 1e-7);
  EXPECT_DOUBLE_EQ(s.precision, 1);
  EXPECT_DOUBLE_EQ(s.recall, 1);
  EXPECT_DOUBLE_EQ(s.fscore, 1);
}

TEST(PointCloudEvaluation, OffsetsAndMissingPartsLowerTheRightScores) {
  PointCloudEvalOptions options;
  options.tau = 0.005;
  options.outlier_cap = 0.05;
  // Shifted by 2 tau: nothing within tau; distances are exactly the shift.
  const PointCloudScores shifted = EvaluatePointCloud(Grid(0.01f), Grid(), options);
  EXPECT_NEAR(shifted.accuracy_mean, 0.01, 1e-6);
  EXPECT_NEAR(shifted.completeness_median, 0.01, 1e-6);
  EXPECT_EQ(shifted.fscore, 0);
  // Half the surface reconstructed: precision 1, recall about 1/2.
  const PointCloudScores half = EvaluatePointCloud(Grid(0, 0.5f), Grid(), options);
  EXPECT_DOUBLE_EQ(half.precision, 1);
  EXPECT_NEAR(half.recall, 51.0 / 101.0, 1e-9);
  EXPECT_NEAR(half.fscore, 2 * half.recall / (1 + half.recall), 1e-9);
  // Outliers far away are capped.
  std::vector<Eigen::Vector3f> noisy = Grid();
  noisy.emplace_back(0, 0, 10);
  EXPECT_LT(EvaluatePointCloud(noisy, Grid(), options).accuracy_mean, 0.05 / noisy.size() + 1e-6);
}

TEST(PointCloudEvaluation, BoundingBoxRestrictsBothClouds) {
  PointCloudEvalOptions options;
  options.tau = 0.005;
  options.use_bbox = true;
  options.bbox_min = Eigen::Vector3d(-1, -1, -1);
  options.bbox_max = Eigen::Vector3d(0.5, 2, 1);
  const PointCloudScores s = EvaluatePointCloud(Grid(0, 0.5f), Grid(), options);
  EXPECT_EQ(s.num_gt_points, 51u * 101u);
  EXPECT_DOUBLE_EQ(s.recall, 1);
  options.bbox_max = options.bbox_min;
  EXPECT_THROW(EvaluatePointCloud(Grid(), Grid(), options), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::fusion
