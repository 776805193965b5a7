// Writes a synthetic COLMAP dense workspace with exact ground truth, laid out
// as `colmap image_undistorter` leaves it:
//
//   DIR/images/NAME                     rendered views (PNG)
//   DIR/sparse/{cameras,images,points3D}.bin   GT PINHOLE cameras, sparse points
//                                       with tracks (points2D in the SfM
//                                       convention, +0.5)
//   DIR/stereo/{patch-match.cfg,fusion.cfg} and empty map folders
//   DIR/gt/depth_maps/NAME.bin, DIR/gt/normal_maps/NAME.bin   exact GT maps
//
// Cameras sit on an arc of a sphere cap around the scene and look at it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/sparse_model.h"
#include "model/synth/scene.h"

namespace wtmvs::synth {

struct SynthOptions {
  uint32_t seed = 0;
  int num_images = 10;
  int width = 320;
  int height = 240;
  // Focal length in pixels = focal_factor * width.
  double focal_factor = 1.0;
  // Camera distance from the scene centre, scene units.
  double radius = 4.5;
  double elevation_deg = 35.0;
  // Angular span of the camera arc around the vertical axis.
  double arc_deg = 90.0;
  // Surface samples tried for sparse points (kept if seen by >= 2 views).
  int num_points = 3000;
  double noise_sigma = 0.01;
  // Also write the GT maps as stereo/{depth,normal}_maps/NAME.geometric.bin.
  bool write_gt_as_stereo = false;

  void Check() const;  // throws std::invalid_argument
};

struct SynthResult {
  Scene scene;
  std::vector<std::string> names;
  std::vector<bridge::MvsCamera> cameras;
  bridge::SparseModel model;
};

// Cameras on the arc, looking at the scene centre.
std::vector<bridge::MvsCamera> MakeArcCameras(const SynthOptions& options);

SynthResult SynthesizeWorkspace(const std::string& dir, const SynthOptions& options);

}  // namespace wtmvs::synth
