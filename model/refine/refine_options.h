// Options of the photometric refinement of the network's depth
// (`dense --WTMVS.refine_*`, model/refine/patch_match_refinement.h), without
// LibTorch.
#pragma once

#include <cstdint>
#include <string>

namespace wtmvs::model {

struct RefineOptions {
  // Red-black sweeps of plane propagation and random perturbation after the
  // network (0: off, the network's depth as it is). On by default since
  // 2026-12-17 (docs/model-card.md "Photometric refinement").
  int num_iterations = 4;
  // Starting planes: "network" (the network's depth and normals from it) or
  // "random" (random planes in the depth range: PatchMatch alone, without the
  // network; for ablations).
  std::string init = "network";
  // Zero-mean NCC over a (2 r + 1)^2 window, the plane's homography per source.
  int window_radius = 3;
  // Every this many pixels of the window along each axis (1: all of it; 2:
  // a quarter of the taps over the same area, as Gipuma's sparse windows).
  int window_step = 1;
  // Bilateral NCC (COLMAP's): taps weighted by exp(-dg^2 / (2 sigma^2)) for
  // their grey-level difference dg to the window's centre (images in [0, 1])
  // and alike for their distance (sigma: window_radius). 0: plain NCC.
  double bilateral_sigma_color = 0;
  // A plane's cost: the mean of the best this many sources' 1 - NCC (the rest
  // may be occluded); clamped to the sources available.
  int num_best_sources = 2;
  // The photometric sweeps match a reference against its first this many
  // sources (view selection's ranking) while the network sees all of them:
  // each further source costs the sweeps as much as a source already costs
  // them. 0: all. 4 since 2026-12-22, with 6 sources a reference
  // (docs/model-card.md "Six sources with four in the photometric sweeps").
  int max_sources = 4;
  // Per-pixel sources: each pixel's planes are scored in only the this many
  // of its sources that match its starting plane best (chosen once, before
  // the sweeps; at least num_best_sources). 0: all of them.
  int pixel_sources = 0;
  // A refined pixel keeps its depth when its cost (1 - NCC, in [0, 2]) is at
  // most this; above it the pixel keeps what the network alone gives it (its
  // depth where its confidence passes WTMVS.min_confidence, else none).
  double max_cost = 0.5;
  // Random perturbation of the first sweep: depth by up to this share of the
  // depth, normal by up to normal_perturbation_deg; both halve every sweep.
  double depth_perturbation = 0.02;
  double normal_perturbation_deg = 20.0;
  // Reference windows whose grey-level standard deviation (images in [0, 1])
  // is below this are not matched: nothing to correlate.
  double min_texture_stddev = 0.005;
  // Where the network's confidence is at least trust_confidence, the refined
  // depth stays within trust_band (a share of the network's depth) of the
  // network's: a polish, not a new match, where NCC is ambiguous (repeated
  // texture, far low-parallax ground) and the network was sure. > 1: no
  // pixel is trusted.
  double trust_confidence = 0.5;
  double trust_band = 0.02;
  // The geometric pass (COLMAP's geom_consistency): sweeps that refine each
  // photometric map once every source has one, a plane's cost per source
  // then being its 1 - NCC plus geometric_weight x its forward-backward
  // reprojection error through that source's photometric depth (pixels,
  // capped at geometric_max_error). 0: the photometric maps go to the
  // geometric filter as they are. On by default since 2026-12-18
  // (docs/model-card.md "Geometric pass").
  int geometric_iterations = 2;
  double geometric_weight = 0.3;
  double geometric_max_error = 3.0;
  // The geometric pass's max_sources (0: all).
  int geometric_max_sources = 0;
  // The geometric pass scores a source's window only where its geometric
  // term leaves it a chance of being among the best num_best_sources and of
  // beating the pixel's plane (the same maps, bit for bit; fewer windows).
  // false: every source's window at every plane, the reference it is tested
  // and timed against.
  bool bound_geometric_costs = true;
  // Planar fill (model/refine/planar_fill.h): segments of windows with a
  // grey-level deviation below planar_fill_max_stddev, left unmatched by the
  // sweeps, take the plane the matched pixels on and around them agree on
  // (within planar_fill_tolerance of their depth), inside those pixels'
  // convex hull. On by default since 2026-12-18 (docs/model-card.md
  // "Planar fill").
  bool planar_fill = true;
  double planar_fill_max_stddev = 0.02;
  double planar_fill_tolerance = 0.01;
  // Segment planes (model/refine/planar_fill.h SnapSegmentsToPlanes): after
  // the fill, a segment (the fill's) at least segment_plane_min_share of whose
  // pixels lie within segment_plane_tolerance of one plane has its pixels
  // within segment_plane_max_change of that plane moved onto it (both shares
  // of the reference's depth range). On by default since 2026-12-23: the
  // walks gain 3.2 / 1.7 points within 1 %, the temple through `pipeline`
  // loses 0.2 of coverage, no other row measured more than 0.1
  // (docs/model-card.md "Segment planes").
  bool segment_planes = true;
  double segment_plane_tolerance = 0.01;
  double segment_plane_min_share = 0.3;
  double segment_plane_max_change = 0.03;
  // Segments a quadric fits with an RMS residual below this share of the
  // plane's are curved and keep their depths (0: no test).
  double segment_plane_curvature_ratio = 0.8;
  // Whether the geometric pass's refinement runs them too (the photometric
  // pass's does whenever segment_planes): off, since there they cost the real
  // temple 0.8 points of coverage (docs/model-card.md "Segment planes").
  bool geometric_segment_planes = false;
  uint64_t seed = 0;

  bool enabled() const { return num_iterations > 0; }
  void Check() const;  // throws std::invalid_argument
};

}  // namespace wtmvs::model
