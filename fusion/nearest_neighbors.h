// Nearest-neighbour distances in a 3D point set (a nanoflann KD-tree).
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

namespace wtmvs::fusion {

class PointIndex {
 public:
  // Keeps a copy of `points`.
  explicit PointIndex(std::vector<Eigen::Vector3f> points);
  ~PointIndex();
  PointIndex(const PointIndex&) = delete;
  PointIndex& operator=(const PointIndex&) = delete;

  size_t size() const;
  // Euclidean distance from `query` to the nearest point (+inf if empty).
  double NearestDistance(const Eigen::Vector3f& query) const;
  // Index of the nearest point (size() if empty) and its distance.
  size_t Nearest(const Eigen::Vector3f& query, double* distance = nullptr) const;
  const Eigen::Vector3f& point(size_t i) const;
  // Distances for many queries, in parallel over `num_threads` (<= 0: all).
  std::vector<double> NearestDistances(const std::vector<Eigen::Vector3f>& queries, int num_threads = -1) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wtmvs::fusion
