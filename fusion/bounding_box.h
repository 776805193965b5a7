// Axis-aligned bounding boxes from text files: six numbers
// "min_x min_y min_z max_x max_y max_z" (any line breaks), as `eval
// --Eval.bbox_path` reads them.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace wtmvs::fusion {

struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

// Throws bridge::InputError naming the file (and the line and value of a bad
// number) unless it holds exactly six finite numbers with min <= max.
BoundingBox ReadBoundingBox(const std::string& path);
BoundingBox ParseBoundingBox(const std::vector<std::string>& lines, const std::string& path);

}  // namespace wtmvs::fusion
