// Synthetic scenes with exact ground truth, written in three forms:
//  (1) a COLMAP dense workspace as `colmap image_undistorter` leaves it,
//  (2) the BlendedMVS training layout (blended_images/, cams/ with the sparse
//      depth range, cams/pair.txt, rendered_depth_maps/ PFM),
//  (3) images alone, for real `colmap` SfM.
// The workspace form:
//
//   DIR/images/NAME                     rendered views (PNG)
//   DIR/sparse/{cameras,images,points3D}.bin   GT PINHOLE cameras, sparse points
//                                       with tracks (points2D in the SfM
//                                       convention, +0.5)
//   DIR/stereo/{patch-match.cfg,fusion.cfg} and empty map folders
//   DIR/gt/depth_maps/NAME.bin, DIR/gt/normal_maps/NAME.bin   exact GT maps
//
// Three scene kinds: "object" (objects on a ground plane, cameras on an arc of
// a sphere cap looking at them, like DTU), "walk" (terrain and a street of
// buildings, cameras walking past at eye height, larger depth ranges, like
// Tanks and Temples) and "clutter" (recipe v1: 10-30 floating objects over a
// room, terrain or buildings, with a camera rig drawn per seed). Appearance
// "basic" is training recipe v0 (procedural textures, Lambertian, small
// exposure changes, noise); "rich" adds photographs, low-texture and glossy
// surfaces, stronger exposure changes and blur; "photo" is recipe v1's
// (photographs of the texture pool mixed with procedural, uniform and glossy
// materials, cast shadows, random light, per-view exposure, white balance,
// noise, blur and JPEG artefacts).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/sparse_model.h"
#include "colmap_bridge/view_selection.h"
#include "model/synth/renderer.h"
#include "model/synth/scene.h"

namespace wtmvs::synth {

struct SynthOptions {
  uint32_t seed = 0;
  std::string scene_type = "object";  // object, walk or clutter
  std::string appearance = "basic";   // basic (recipe v0), rich or photo (recipe v1)
  // Camera layout: "" (the scene kind's own: object arc, walk path, clutter
  // random), "arc" (MakeArcCameras), "walk" (MakeWalkCameras) or "random"
  // (MakeRandomRigCameras).
  std::string camera_rig;
  // random rig: neighbour spacing drawn log-uniform in [min, max] degrees
  // (recipe v1: 3-30; recipe v2: 6-45).
  double rig_min_spacing_deg = 3.0;
  double rig_max_spacing_deg = 30.0;
  // Photographs from the texture pool's half (train, val or all; see
  // texture_pool.h). "" = rich: skimage's default eight, photo: train.
  std::string texture_split;
  // rich: folder of texture photographs ("" = the CC0 / public-domain images
  // of python3-skimage when installed, else procedural textures only).
  std::string texture_path;
  // walk: length of the camera path along x, scene units.
  double walk_length = 8.0;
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
  double noise_sigma = 0.01;  // basic and rich; photo draws its own per scene
  // rich/photo: share of surfaces painted nearly uniform (contrast 0.06),
  // taken from the procedural ones, past them from the photographs; < 0 =
  // the appearance's own (rich 0.15, photo 0.12). Geometry and rigs stay
  // the seed's, and so do the photographs and gloss while the share leaves
  // the photographs' own (photo 0.5, rich 0.4) whole.
  double low_texture_share = -1;
  // Also write the GT maps as stereo/{depth,normal}_maps/NAME.geometric.bin.
  bool write_gt_as_stereo = false;

  void Check() const;  // throws std::invalid_argument
};

struct SynthResult {
  Scene scene;
  std::vector<std::string> names;
  std::vector<bridge::MvsCamera> cameras;
  std::vector<RenderedView> views;
  bridge::SparseModel model;
  std::string rig;  // the camera rig, in words (random rigs: kind and spacing)
};

// Cameras on the arc, looking at the scene centre.
std::vector<bridge::MvsCamera> MakeArcCameras(const SynthOptions& options);
// Cameras on a path along x at y = -5, 1.8 units up, looking across the
// street (towards +y) with the view direction panning along the path.
std::vector<bridge::MvsCamera> MakeWalkCameras(const SynthOptions& options);

// Recipe v1 rigs as users shoot them, drawn from `options.seed` around the
// clutter cluster at (0, 0, 1.2): an orbit (arc, or a full ring when the arc
// reaches 360 degrees) of radius 4-6.5 with rig_min/max_spacing_deg (3-30) between neighbours
// (log-uniform), a sideways walk with the same angular steps, or a forward
// walk towards the cluster; focal length 0.6-1.5 x width, hand-held jitter
// of position and aim, roll up to 10 degrees. `scene` gives the ground height.
// `*description` (if given) receives e.g. "orbit 12.3 deg".
std::vector<bridge::MvsCamera> MakeRandomRigCameras(const SynthOptions& options, const Scene& scene,
                                                    std::string* description = nullptr);

// Renders the views and builds the sparse model; writes nothing.
SynthResult SynthesizeScene(const SynthOptions& options);

// Form (1), plus DIR/gt/points.ply (see WriteGtPointCloud).
void WriteColmapWorkspace(const std::string& dir, const SynthResult& result, const SynthOptions& options);
SynthResult SynthesizeWorkspace(const std::string& dir, const SynthOptions& options);

// Form (2) under ROOT/SCENE, with `num_src_images` sources per view in
// pair.txt (colmap2mvsnet's score) and per-view depth ranges from the sparse
// points (COLMAP's rule), as they would come from a real reconstruction.
void WriteBlendedMvsScene(const std::string& root, const std::string& scene, const SynthResult& result,
                          int num_src_images = 10,
                          bridge::ViewSelectionRule rule = bridge::ViewSelectionRule::kMvsnet);

// Form (3): DIR/NAME for every view.
void WriteImages(const std::string& dir, const SynthResult& result);

// A GT point cloud (PLY, world normals) from every `stride`-th pixel of every
// view's GT depth.
void WriteGtPointCloud(const std::string& path, const SynthResult& result, int stride = 2);

}  // namespace wtmvs::synth
