// Analytic scenes for synthetic ground truth (z up): ground planes, boxes,
// spheres and smooth heightfields (terrain). Ray casting gives exact depth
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
};

struct Primitive {
  enum class Type { kGround, kSphere, kBox, kHeightfield };
  Type type = Type::kGround;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  // kGround: half size in x and y (z = center.z); kSphere: radius in x;
  // kBox: half extents; kHeightfield: half size in x and y, base height
  // center.z, z = center.z + sum of `waves`.
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  double yaw = 0;  // kBox: rotation about z, radians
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

// "Rich" appearance on top of a scene's procedural materials: some surfaces
// get photographs from `textures` (if any), some low texture, some glossy
// (specular) surfaces. Deterministic from `seed`; geometry is unchanged.
void ApplyRichAppearance(uint32_t seed, std::vector<bridge::RgbImage> textures, Scene* scene);

// Photographs to texture with: `names` in `dir`, or every .png/.jpg in `dir`
// (sorted by name) when `names` is empty; each reduced to at most 256 pixels
// on its long side. A missing dir gives none.
std::vector<bridge::RgbImage> LoadTextures(const std::string& dir, const std::vector<std::string>& names = {});

// The default photographs: CC0 / public-domain images from scikit-image's
// data folder (Debian's python3-skimage; licences in docs/model-card.md),
// or none when that package is not installed.
std::vector<bridge::RgbImage> DefaultTextures();

}  // namespace wtmvs::synth
