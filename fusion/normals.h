// Normal maps from depth maps. `colmap stereo_fusion` needs a normal map for
// every depth map (all-zero normals fuse to nothing), oriented consistently.
#pragma once

#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"

namespace wtmvs::fusion {

struct NormalEstimationOptions {
  // Neighbours whose depth differs from the centre by more than this fraction
  // are treated as across a depth edge and not used.
  double max_relative_depth_jump = 0.05;
  // Pixels without a plane from their direct neighbours try the nearest
  // usable ones within this many pixels along each axis.
  int fallback_radius = 3;

  void Check() const;  // throws std::invalid_argument
};

// Camera-frame unit normals [H, W, 3] from a depth map (camera z, <= 0
// invalid) and the camera of the map's size, as PatchMatchStereo writes them:
// a unit normal facing the camera (n . ray < 0) wherever depth > 0, (0, 0, 0)
// exactly where depth <= 0. Each normal is the cross product of the
// back-projected horizontal and vertical neighbour differences (central where
// both neighbours are valid, one-sided otherwise); pixels without a valid
// neighbour in both directions use the nearest valid ones within
// fallback_radius, and failing that the reversed viewing ray. Never produces
// NaN or Inf.
bridge::Mat NormalsFromDepth(const bridge::Mat& depth, const bridge::MvsCamera& camera,
                             const NormalEstimationOptions& options = {});

}  // namespace wtmvs::fusion
