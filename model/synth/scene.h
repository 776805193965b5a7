// Analytic scenes for synthetic ground truth (z up): ground planes, boxes,
// spheres, capped cylinders (boxes and cylinders optionally rotated in 3D)
// and smooth heightfields (terrain). Ray casting gives exact depth
// and normals (heightfields to 1e-9 by safe marching and bisection);
// Distance() gives the distance of a point to the surface (exact for planes,
// boxes and spheres, first order for heightfields).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "colmap_bridge/image_io.h"

namespace wtmvs::synth {

struct Material {
  Eigen::Vector3d color_a = Eigen::Vector3d(0.8, 0.6, 0.4);
  Eigen::Vector3d color_b = Eigen::Vector3d(0.2, 0.3, 0.5);
  double frequency = 4.0;  // texture cycles per scene unit at the base octave
  uint32_t seed = 0;
  // Texture contrast around the mean colour (1: full; ~0.05: low texture).
  double contrast = 1.0;
  // Index into Scene::textures (a photograph, mapped tri-planar at
  // `frequency` tiles per unit / 4), or -1 for procedural noise.
  int texture = -1;
  // Blinn-Phong specular weight and exponent (0: Lambertian only).
  double specular = 0.0;
  double shininess = 32.0;
  // Photographs only: per-channel colour gain.
  Eigen::Vector3d tint = Eigen::Vector3d::Ones();
};

struct Primitive {
  enum class Type { kGround, kSphere, kBox, kHeightfield, kCylinder };
  Type type = Type::kGround;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  // kGround: half size in x and y (z = center.z); kSphere: radius in x;
  // kBox: half extents; kHeightfield: half size in x and y, base height
  // center.z, z = center.z + sum of `waves`; kCylinder: radius in x, half
  // length in z (axis along local z).
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  double yaw = 0;  // kBox: rotation about z, radians
  // kBox, kCylinder: world-from-local rotation, used when `rotated` (applied
  // after yaw for boxes).
  bool rotated = false;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  // False for a background that encloses the light (a room's walls).
  bool casts_shadow = true;
  // kHeightfield: (kx, ky, phase, amplitude) of amplitude * sin(kx x + ky y + phase).
  std::vector<Eigen::Vector4d> waves;
  Material material;
};

struct Hit {
  double t = 0;                 // ray parameter
  Eigen::Vector3d point;        // world
  Eigen::Vector3d normal;       // world, unit, facing the ray origin
  int primitive = -1;
};

class Scene {
 public:
  std::vector<Primitive> primitives;
  std::vector<bridge::RgbImage> textures;

  // Nearest intersection with t > t_min.
  std::optional<Hit> Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                               double t_min = 1e-9) const;
  // Unsigned distance from p to the nearest surface.
  double Distance(const Eigen::Vector3d& p) const;
  // Albedo of a surface point (procedural multi-octave value noise).
  Eigen::Vector3d Albedo(const Hit& hit) const;
};

// Height of a kHeightfield primitive at (x, y) and its gradient.
double HeightfieldHeight(const Primitive& field, double x, double y, Eigen::Vector2d* gradient = nullptr);

// Several boxes and spheres on a ground plane of half size `extent`,
// deterministic from `seed` (training recipe v0; do not change its output).
Scene MakeObjectScene(uint32_t seed, double extent = 2.0);

// An open scene: rolling terrain of half size `extent` with a street of
// buildings (boxes) and round shrubs (spheres) along y in [1, 7]; cameras
// walk along y = -5 (see MakeWalkCameras). Deterministic from `seed`.
Scene MakeWalkScene(uint32_t seed, double extent = 16.0);

// Recipe v1 geometry: 10-30 floating boxes, spheres, cylinders, discs and
// thin rods, rotated at random, in a cluster of radius ~2.2 around
// (0, 0, 1.2), over one of three backgrounds: a room (a box seen from inside,
// casts no shadow), rolling terrain, or a ground plane ringed by buildings.
// Deterministic from `seed`; materials procedural (see ApplyRichAppearance).
// `*background` (if given) receives 0 room, 1 terrain, 2 buildings.
Scene MakeClutterScene(uint32_t seed, int* background = nullptr);

// Mixture of surface kinds assigned by ApplyRichAppearance.
struct AppearanceMix {
  double photo_share = 0.4;        // photographic texture
  double low_texture_share = 0.15; // nearly uniform paint (never the first primitive)
  double gloss_share = 0.3;        // Blinn-Phong highlight on top
  // Recipe v1 extras (0 keeps the rich v0 draws): photo scale varied by up
  // to this factor either way, and colour tint of photographs up to +-tint.
  double scale_range = 1.0;
  double tint = 0.0;
};
AppearanceMix RichMix();   // the `rich` appearance
AppearanceMix PhotoMix();  // recipe v1 (`photo` appearance)
// `mix` with `share` (0-1) of its surfaces nearly uniform, taken from the
// procedural share first, then from the photographs'.
AppearanceMix WithLowTextureShare(AppearanceMix mix, double share);

// "Rich" appearance on top of a scene's procedural materials: some surfaces
// get photographs from `textures` (if any), some low texture, some glossy
// (specular) surfaces. Deterministic from `seed`; geometry is unchanged.
void ApplyRichAppearance(uint32_t seed, std::vector<bridge::RgbImage> textures, Scene* scene,
                         const AppearanceMix& mix = RichMix());

// Photographs to texture with: `names` in `dir`, or every .png/.jpg in `dir`
// (sorted by name) when `names` is empty; each reduced to at most `long_side`
// pixels on its long side. Missing files and a missing dir give none.
std::vector<bridge::RgbImage> LoadTextures(const std::string& dir, const std::vector<std::string>& names = {},
                                           int long_side = 256);

// The default photographs: CC0 / public-domain images from scikit-image's
// data folder (Debian's python3-skimage; licences in docs/model-card.md),
// or none when that package is not installed.
std::vector<bridge::RgbImage> DefaultTextures();

}  // namespace wtmvs::synth
