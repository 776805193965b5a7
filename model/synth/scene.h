// Analytic scenes for synthetic ground truth: a textured ground plane with
// boxes and spheres on it (z up). Ray casting gives exact depth and normals;
// Distance() gives the exact distance of any point to the surface.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Dense>

namespace wtmvs::synth {

struct Material {
  Eigen::Vector3d color_a = Eigen::Vector3d(0.8, 0.6, 0.4);
  Eigen::Vector3d color_b = Eigen::Vector3d(0.2, 0.3, 0.5);
  double frequency = 4.0;  // texture cycles per scene unit at the base octave
  uint32_t seed = 0;
};

struct Primitive {
  enum class Type { kGround, kSphere, kBox };
  Type type = Type::kGround;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  // kGround: half size in x and y (z = center.z); kSphere: radius in x;
  // kBox: half extents.
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  double yaw = 0;  // kBox: rotation about z, radians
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

  // Nearest intersection with t > t_min.
  std::optional<Hit> Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                               double t_min = 1e-9) const;
  // Unsigned distance from p to the nearest surface.
  double Distance(const Eigen::Vector3d& p) const;
  // Albedo of a surface point (procedural multi-octave value noise).
  Eigen::Vector3d Albedo(const Hit& hit) const;
};

// Several boxes and spheres on a ground plane of half size `extent`,
// deterministic from `seed`.
Scene MakeObjectScene(uint32_t seed, double extent = 2.0);

}  // namespace wtmvs::synth
