// Multi-view geometric consistency filter over depth maps (the check that
// turns photometric into geometric maps): a reference pixel survives when at
// least min_num_consistent neighbour views agree with it. A neighbour agrees
// when the reference point, projected into it, back-projected with its depth
// (nearest pixel) and projected back into the reference lands within
// max_reproj_error pixels and within max_relative_depth_error of the
// reference depth, and (as COLMAP's filter_min_triangulation_angle) the rays
// from the two camera centres to the reference point meet at an angle of at
// least min_triangulation_angle_deg: a neighbour too close to the reference
// for that point's depth to be measured is no witness for it.
#pragma once

#include <vector>

#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"

namespace wtmvs::fusion {

struct ConsistencyFilterOptions {
  double max_reproj_error = 1.0;           // pixels of the reference map
  double max_relative_depth_error = 0.01;  // |z'' - d| / d
  int min_num_consistent = 2;              // agreeing neighbour views
  double min_triangulation_angle_deg = 0;  // per agreeing view; 0: any

  void Check() const;  // throws std::invalid_argument
};

// A depth map with the camera of its size (K scaled to the map).
struct DepthView {
  const bridge::Mat* depth = nullptr;
  bridge::MvsCamera camera;
};

// Filters views[ref] against views[neighbours]. Returns the filtered depth
// (0 where rejected); *num_consistent, if given, receives the agreeing-view
// count per pixel as a 1-channel map.
bridge::Mat FilterDepthMap(size_t ref, const std::vector<DepthView>& views, const std::vector<size_t>& neighbours,
                           const ConsistencyFilterOptions& options, bridge::Mat* num_consistent = nullptr);

}  // namespace wtmvs::fusion
