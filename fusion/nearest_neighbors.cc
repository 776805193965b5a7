#include "fusion/nearest_neighbors.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include <nanoflann.hpp>

namespace wtmvs::fusion {

namespace {

// nanoflann's dataset adaptor over a vector of points.
struct Cloud {
  std::vector<Eigen::Vector3f> points;
  size_t kdtree_get_point_count() const { return points.size(); }
  float kdtree_get_pt(size_t i, size_t dim) const { return points[i](static_cast<int>(dim)); }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>, Cloud, 3, size_t>;

}  // namespace

struct PointIndex::Impl {
  Cloud cloud;
  std::unique_ptr<Tree> tree;
};

PointIndex::PointIndex(std::vector<Eigen::Vector3f> points) : impl_(std::make_unique<Impl>()) {
  impl_->cloud.points = std::move(points);
  impl_->tree = std::make_unique<Tree>(3, impl_->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  impl_->tree->buildIndex();
}

PointIndex::~PointIndex() = default;

size_t PointIndex::size() const { return impl_->cloud.points.size(); }

size_t PointIndex::Nearest(const Eigen::Vector3f& query, double* distance) const {
  if (impl_->cloud.points.empty()) {
    if (distance) *distance = std::numeric_limits<double>::infinity();
    return 0;
  }
  size_t index = 0;
  float dist_sq = 0;
  impl_->tree->knnSearch(query.data(), 1, &index, &dist_sq);
  // Exact distance in double (the tree's float accumulation is only used to find the point).
  if (distance) *distance = (impl_->cloud.points[index].cast<double>() - query.cast<double>()).norm();
  return index;
}

const Eigen::Vector3f& PointIndex::point(size_t i) const { return impl_->cloud.points.at(i); }

double PointIndex::NearestDistance(const Eigen::Vector3f& query) const {
  double d = 0;
  Nearest(query, &d);
  return d;
}

std::vector<double> PointIndex::NearestDistances(const std::vector<Eigen::Vector3f>& queries, int num_threads) const {
  std::vector<double> out(queries.size());
  const int threads = std::max(1, num_threads > 0 ? num_threads : static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) {
    workers.emplace_back([&, t] {
      for (size_t i = t; i < queries.size(); i += threads) out[i] = NearestDistance(queries[i]);
    });
  }
  for (auto& w : workers) w.join();
  return out;
}

}  // namespace wtmvs::fusion
