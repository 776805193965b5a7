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

}  // namespace wtmvs::model
