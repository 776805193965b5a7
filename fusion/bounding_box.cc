#include "fusion/bounding_box.h"

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::fusion {

BoundingBox ReadBoundingBox(const std::string& path) { return ParseBoundingBox(bridge::ReadTextLines(path), path); }

BoundingBox ParseBoundingBox(const std::vector<std::string>& lines, const std::string& path) {
  std::vector<double> v;
  for (size_t i = 0; i < lines.size(); ++i) {
    for (const auto& token : bridge::SplitWhitespace(lines[i])) {
      v.push_back(bridge::ParseFiniteDouble(token, path, i + 1, "bounding-box coordinate"));
    }
  }
  if (v.size() != 6) {
    bridge::ThrowInputError(path, bridge::Str("expected 6 numbers: min_x min_y min_z max_x max_y max_z, found ",
                                              v.size()));
  }
  BoundingBox box;
  box.min = Eigen::Vector3d(v[0], v[1], v[2]);
  box.max = Eigen::Vector3d(v[3], v[4], v[5]);
  if ((box.min.array() > box.max.array()).any()) {
    bridge::ThrowInputError(path, "a minimum exceeds its maximum (order: min_x min_y min_z max_x max_y max_z)");
  }
  return box;
}

}  // namespace wtmvs::fusion
