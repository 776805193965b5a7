// Built-in fusion of a workspace's depth and normal maps into a point cloud,
// for machines without COLMAP. Writes the same files as `colmap
// stereo_fusion`: OUTPUT (binary PLY, COLMAP's layout) and OUTPUT.vis
// (uint64 N, then per point uint32 k and k uint32 MVS image indices, the
// 0-based model order).
//  - "standard": COLMAP's StereoFusion rule. From every unfused pixel, a
//    traversal projects the accepted points into the overlapping images
//    (ranked by shared sparse points, check_num_images of them) and accepts
//    a pixel when, against the first pixel, its reprojection error, relative
//    depth error and normal angle are within the limits; points with at least
//    min_num_pixels accepted pixels are output as the median position, normal
//    and colour.
//  - "dynamic": per-pixel dynamic consistency (as in D2HC-RMVSNet / many
//    MVSNet fusions): a pixel survives when, for some n >= 2, at least n
//    neighbour views agree within n x max_reproj_error / 4 pixels and
//    n x max_depth_error / 4 relative depth; the output point is the mean of
//    the pixel's point and the agreeing views' points. Every surviving pixel
//    of every image gives a point.
#pragma once

#include <string>

namespace wtmvs::fusion {

struct BuiltinFusionOptions {
  std::string mode = "standard";  // standard or dynamic
  std::string input_type = "geometric";
  int min_num_pixels = 5;  // clamped to the number of images + 1, as for colmap
  int max_num_pixels = 10000;
  int max_traversal_depth = 100;
  double max_reproj_error = 2.0;  // pixels
  double max_depth_error = 0.01;  // relative
  double max_normal_error = 10.0;  // degrees
  int check_num_images = 50;

  void Check() const;  // throws std::invalid_argument
};

struct BuiltinFusionResult {
  size_t num_points = 0;
  int num_images = 0;
};

// Fuses the images listed in WORKSPACE/stereo/fusion.cfg into output_path
// (+ .vis), written atomically. Throws bridge::InputError naming the file for
// a missing or malformed input.
BuiltinFusionResult RunBuiltinFusion(const std::string& workspace_path, const std::string& output_path,
                                     const BuiltinFusionOptions& options);

}  // namespace wtmvs::fusion
