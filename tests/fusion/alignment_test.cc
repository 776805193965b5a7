#include "fusion/alignment.h"

#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "tests/testing/testing.h"

namespace wtmvs::fusion {
namespace {

TEST(Alignment, RecoversASimilarityDespiteAnOutlier) {
  Similarity truth;
  truth.scale = 2.5;
  truth.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  truth.t = Eigen::Vector3d(1, -2, 0.5);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 12; ++i) {
    src.emplace_back(u(rng), u(rng), u(rng));
    dst.push_back(truth(src.back()));
  }
  dst[4] += Eigen::Vector3d(3, 0, 0);  // a badly registered camera
  const AlignmentResult a = AlignPoints(src, dst);
  EXPECT_EQ(a.num_inliers, 11u);
  EXPECT_NEAR(a.transform.scale, truth.scale, 1e-9);
  EXPECT_TRUE(a.transform.R.isApprox(truth.R, 1e-9));
  EXPECT_TRUE(a.transform.t.isApprox(truth.t, 1e-9));
  EXPECT_LT(a.rms_error, 1e-9);
}

TEST(Alignment, ModelsAreMatchedByImageName) {
  bridge::SparseModel target = testing::MakeGridModel(5, 10);
  int k = 0;
  for (auto& [id, image] : target.images) {  // non-collinear centres
    const Eigen::Vector3d centre(k, k * k * 0.3, 0.1 * k);
    image.tvec = -image.RotationMatrix() * centre;
    ++k;
  }
  bridge::SparseModel source = target;
  // source = target frame scaled by 0.5 and shifted: x_s = 0.5 x_t + c.
  const Eigen::Vector3d c(1, 2, 3);
  for (auto& [id, image] : source.images) {
    const Eigen::Vector3d centre = 0.5 * image.ProjectionCenter() + c;
    image.tvec = -image.RotationMatrix() * centre;
  }
  const AlignmentResult a = AlignModelsByCameraCenters(source, target);
  EXPECT_EQ(a.num_correspondences, 5u);
  EXPECT_NEAR(a.transform.scale, 2.0, 1e-9);
  EXPECT_LT(a.transform(c).norm(), 1e-9);  // source point c is the target origin
}

TEST(Alignment, RejectsDegenerateInput) {
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_THROW(AlignPoints(line, line), std::invalid_argument);
  EXPECT_THROW(AlignPoints({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::fusion
