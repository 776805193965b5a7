// Occlusion fill of a filtered depth map (the classic hole filling of
// two-view stereo, e.g. Hirschmueller's SGM, generalised to epipolar lines):
// a pixel the geometric filter left without depth takes the background depth
// of the nearest kept pixels along its epipolar line with a source, when
// that depth is what the sources' own maps allow: every source either sees
// the point outside its image or sees it, or something in front of it, at
// its pixel. Pixels occluded in every source, or outside their images (the
// strip along the reference's border that the other view of a stereo pair
// misses), have no match, so the filter cannot keep them; this is their best
// guess. Not in the paper; docs/model.md "Occlusion fill".
#pragma once

#include <vector>

#include "colmap_bridge/mat_io.h"
#include "fusion/consistency_filter.h"

namespace wtmvs::fusion {

struct OcclusionFillOptions {
  // The nearest kept pixels are looked for this far along the epipolar line
  // on each side, as a share of the map's larger side.
  double max_gap = 0.1;
  // A kept pixel anchors the fill only where it begins a run of at least
  // this many kept pixels along the line (stray survivors anchor nothing).
  int min_run = 5;
  // A source rules a depth out when its own depth at the point's pixel is
  // more than this share beyond the point (it sees through it).
  double max_relative_depth_error = 0.01;

  void Check() const;  // throws std::invalid_argument
};

// Fills the pixels of `filtered` (views[ref]'s size and camera; 0: no depth)
// from their epipolar lines with views[sources[0]], .., tried in that order:
// between two kept pixels the larger of their depths (the background's), and
// between a kept pixel and the map's border that pixel's depth where the
// point falls outside every source image. views[sources[k]].depth are the
// sources' maps the check reads (their photometric maps). Returns the filled
// map; *num_filled, if given, receives how many pixels were filled.
bridge::Mat FillOccludedPixels(const bridge::Mat& filtered, size_t ref, const std::vector<DepthView>& views,
                               const std::vector<size_t>& sources, const OcclusionFillOptions& options,
                               size_t* num_filled = nullptr);

}  // namespace wtmvs::fusion
