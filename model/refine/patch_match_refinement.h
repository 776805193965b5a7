// Photometric refinement of a depth map against its source images: the
// network's depth and normals are the starting planes of a PatchMatch
// (Bleyer et al. 2011; Galliani et al.'s red-black scheme, Gipuma 2015):
// every pixel holds a plane (depth, normal), scored by the zero-mean NCC of
// its window warped into each source by the plane's homography; each sweep
// first tries the planes of 8 neighbours (1 and 5 pixels away along each
// axis), then random perturbations of its own, keeping whatever lowers the
// cost. Not in the paper; on by default (docs/model.md "Photometric refinement").
#pragma once

#include <vector>

#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"
#include "fusion/consistency_filter.h"
#include "model/refine/refine_options.h"

namespace wtmvs::model {

// A grey image in [0, 1], row-major [height, width], and its camera at that size.
struct GreyView {
  int width = 0;
  int height = 0;
  std::vector<float> grey;
  bridge::MvsCamera camera;
};

// The grey (channel mean) of a planar RGB image (colmap_bridge/image_io.h layout).
std::vector<float> GreyFromPlanarRgb(const std::vector<float>& rgb, int width, int height);

struct RefinedDepth {
  bridge::Mat depth;    // [H, W]: the refined depth, 0 where unmatched or cost > max_cost
  bridge::Mat normals;  // [H, W, 3]: camera-frame unit normals facing the camera; 0 where depth is 0
  bridge::Mat cost;     // [H, W]: the final cost, 1 - NCC in [0, 2] (2: no match)
  // [H, W] with options.segment_planes (empty without): unmatched pixels
  // whose starting depth the segment planes moved onto their segment's
  // plane: that depth; 0 elsewhere. A caller that keeps the start's depth
  // where the refinement did not match takes this depth instead.
  bridge::Mat unmatched_on_plane;
};

// Refines `initial_depth` (the reference's size; <= 0: no estimate, drawn at
// random in [depth_min, depth_max]) against `sources`. Where `confidence`
// (empty, or the initial depth's size) is at least options.trust_confidence,
// the plane's depth stays within options.trust_band of the initial depth;
// elsewhere it may go anywhere in [depth_min / 2, 2 depth_max]. Pixels whose
// window has no texture (options.min_texture_stddev) or whose best cost stays
// above options.max_cost get depth 0. Deterministic for a given
// options.seed, whatever the number of threads (at::parallel_for over rows).
//
// `source_depths` (empty, or one per source: its depth map and the camera
// at the map's size) adds the geometric term: a plane's cost in source s is
// then 1 - NCC + options.geometric_weight x min(e_s,
// options.geometric_max_error), e_s the distance (reference pixels) from
// the pixel to its round trip through s's depth map (options.max_cost then
// bounds that sum).
RefinedDepth RefineDepthMap(const GreyView& reference, const std::vector<GreyView>& sources,
                            const bridge::Mat& initial_depth, const bridge::Mat& confidence, double depth_min,
                            double depth_max, const RefineOptions& options,
                            const std::vector<fusion::DepthView>& source_depths = {});

}  // namespace wtmvs::model
