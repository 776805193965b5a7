#include "fusion/nearest_neighbors.h"

#include <random>

#include <gtest/gtest.h>

namespace wtmvs::fusion {
namespace {

TEST(NearestNeighbors, MatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<Eigen::Vector3f> points(2000), queries(300);
  for (auto& p : points) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
  for (auto& q : queries) q = Eigen::Vector3f(u(rng), u(rng), u(rng)) * 1.3f;
  const PointIndex index(points);
  ASSERT_EQ(index.size(), points.size());
  const std::vector<double> d = index.NearestDistances(queries, 2);
  for (size_t i = 0; i < queries.size(); ++i) {
    double best = 1e9;
    for (const auto& p : points) best = std::min(best, (p.cast<double>() - queries[i].cast<double>()).norm());
    ASSERT_NEAR(d[i], best, 1e-9);
    ASSERT_EQ(index.NearestDistance(queries[i]), d[i]);
  }
  EXPECT_TRUE(std::isinf(PointIndex({}).NearestDistance(Eigen::Vector3f::Zero())));
}

}  // namespace
}  // namespace wtmvs::fusion
