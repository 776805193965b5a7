// Planar fill of untextured regions (a planar prior, after ACMP: Xu & Tao
// 2020): where a reference window has too little texture for NCC, the
// refinement's sweeps leave the pixel unmatched. A segment of such pixels
// (connected, of nearly the same grey level: one face of a uniform wall)
// takes the plane that the confidently matched pixels on and around it
// agree on (RANSAC over their 3D points), inside the convex hull of the
// pixels that agree: interpolation between matched depth, never
// extrapolation, and nothing where the matched pixels around do not lie on
// one plane (a sky over rooftops at many depths). Not in the paper; a step of
// the refinement, on by default (`--WTMVS.refine_planar_fill`, docs/model.md
// "Planar fill").
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Dense>

namespace wtmvs::model {

// What the fill reads of the reference view ([H * W] row-major each).
struct PlanarFillInput {
  int width = 0;
  int height = 0;
  Eigen::Matrix3d K_inv = Eigen::Matrix3d::Identity();  // pixel (c, r, 1) to ray
  int window_reach = 3;                                  // the matching window's largest offset (pixels)
  const std::vector<float>* grey = nullptr;              // the image, in [0, 1]
  const std::vector<float>* window_mean = nullptr;       // grey mean of each pixel's window
  const std::vector<float>* window_stddev = nullptr;     // its standard deviation
  const std::vector<float>* lower = nullptr;             // the depth band a pixel's plane may take
  const std::vector<float>* upper = nullptr;
};

struct PlanarFillOptions {
  double max_stddev = 0.02;     // windows below this grey-level deviation are untextured
  double tolerance = 0.01;      // relative depth distance of a pixel that agrees with a plane
  float anchor_max_cost = 0.3;  // matched pixels whose cost is at most this are anchors
  float matched_cost = 0.5;     // pixels whose cost is above this are unmatched (the fill's targets)
  uint64_t seed = 0;
};

// The per-pixel planes the fill reads and writes ([H * W] each): depth,
// camera-frame unit normal facing the camera, cost (1 - NCC; above
// options.matched_cost: unmatched). A filled pixel gets the plane's depth and
// normal and cost options.matched_cost. Returns the number of filled pixels.
// Deterministic for a given options.seed.
int FillUntexturedByPlanes(const PlanarFillInput& input, const PlanarFillOptions& options,
                           std::vector<double>* depth, std::vector<Eigen::Vector3d>* normal,
                           std::vector<float>* cost);

// Segment planes: on a uniform face the sweeps' and the network's depths
// scatter around the face (NCC has nothing to pin them to). Where at least
// options.min_share of a segment's pixels (the fill's segments) lie within
// options.tolerance of one plane (RANSAC over the segment's own depths), the
// least-squares plane of the pixels within options.max_change of it takes
// them, unless a quadric fits them much better (options.curvature_ratio): a
// segment-wise smoothness prior for flat faces that never moves a pixel
// farther than max_change. Not in the paper; `--WTMVS.refine_segment_planes`,
// docs/model.md "Segment planes".
struct SegmentPlaneOptions {
  double max_stddev = 0.02;  // windows below this grey-level deviation are untextured (the fill's segments)
  double tolerance = 0.01;   // depth distance (scene units) of a pixel that agrees with the segment's plane
  double min_share = 0.3;    // of the segment's pixels with depth, those that must agree
  double max_change = 0.03;  // depth distance (scene units) beyond which a pixel keeps its depth
  // A segment whose pixels near the plane a quadric (in inverse depth) fits
  // with an RMS residual below this share of the plane's is curved (a
  // uniform pot or leaf) and keeps its depths; 0: no such test.
  double curvature_ratio = 0.8;
  uint64_t seed = 0;
};

// `depth` is the map as it will be written (0: no depth; those pixels are
// neither used nor moved). A moved pixel gets the plane's depth and normal;
// `moved` (optional, [H * W]) is set to 1 there. Returns the number of moved
// pixels. Deterministic for a given options.seed.
int SnapSegmentsToPlanes(const PlanarFillInput& input, const SegmentPlaneOptions& options,
                         std::vector<double>* depth, std::vector<Eigen::Vector3d>* normal,
                         std::vector<char>* moved = nullptr);

}  // namespace wtmvs::model
