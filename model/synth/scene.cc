#include "model/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>

#include "colmap_bridge/file_utils.h"

namespace wtmvs::synth {

namespace {

uint32_t Hash(int x, int y, int z, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B1u;
  h ^= static_cast<uint32_t>(x) * 0x85EBCA77u;
  h = (h << 13) | (h >> 19);
  h ^= static_cast<uint32_t>(y) * 0xC2B2AE3Du;
  h = (h << 17) | (h >> 15);
  h ^= static_cast<uint32_t>(z) * 0x27D4EB2Fu;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return h;
}

double Lattice(int x, int y, int z, uint32_t seed) {
  return (Hash(x, y, z, seed) & 0xFFFFFF) / static_cast<double>(0xFFFFFF);
}

double Smooth(double t) { return t * t * (3 - 2 * t); }

// Trilinear value noise in [0, 1].
double ValueNoise(const Eigen::Vector3d& p, uint32_t seed) {
  const int x0 = static_cast<int>(std::floor(p.x()));
  const int y0 = static_cast<int>(std::floor(p.y()));
  const int z0 = static_cast<int>(std::floor(p.z()));
  const double fx = Smooth(p.x() - x0), fy = Smooth(p.y() - y0), fz = Smooth(p.z() - z0);
  double v = 0;
  for (int dz = 0; dz < 2; ++dz) {
    for (int dy = 0; dy < 2; ++dy) {
      for (int dx = 0; dx < 2; ++dx) {
        const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * (dz ? fz : 1 - fz);
        v += w * Lattice(x0 + dx, y0 + dy, z0 + dz, seed);
      }
    }
  }
  return v;
}

Eigen::Vector3d ToBoxFrame(const Primitive& box, const Eigen::Vector3d& p) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const Eigen::Vector3d d = p - box.center;
  return Eigen::Vector3d(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
}

Eigen::Vector3d FromBoxFrameDir(const Primitive& box, const Eigen::Vector3d& v) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  return Eigen::Vector3d(c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z());
}

// Bounds of a heightfield: base +- sum of |amplitude|, and the gradient
// bound sum |amplitude| * |k|.
void HeightfieldBounds(const Primitive& field, double* amplitude, double* slope) {
  *amplitude = 0;
  *slope = 0;
  for (const auto& w : field.waves) {
    *amplitude += std::abs(w(3));
    *slope += std::abs(w(3)) * std::hypot(w(0), w(1));
  }
}

// First root of f(t) = z(t) - h(x(t), y(t)) by steps of max(f / L, 0.05)
// (L bounds |f'|, so f / L never passes the first root; the 0.05 floor could
// only skip a crest grazed for under 0.05 units), finished by regula falsi
// to |f| < 1e-10.
bool IntersectHeightfield(const Primitive& field, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                          double t_min, double* t_out, Eigen::Vector3d* n_out) {
  double amplitude = 0, slope = 0;
  HeightfieldBounds(field, &amplitude, &slope);
  const double z_lo = field.center.z() - amplitude - 1e-9, z_hi = field.center.z() + amplitude + 1e-9;
  // Clip the ray to the slab and the x/y extent.
  double t0 = t_min, t1 = std::numeric_limits<double>::infinity();
  auto clip = [&](double origin, double dir, double lo, double hi) {
    if (std::abs(dir) < 1e-15) return origin >= lo && origin <= hi;
    double ta = (lo - origin) / dir, tb = (hi - origin) / dir;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    return t0 <= t1;
  };
  if (!clip(o.z(), d.z(), z_lo, z_hi) ||
      !clip(o.x(), d.x(), field.center.x() - field.size.x(), field.center.x() + field.size.x()) ||
      !clip(o.y(), d.y(), field.center.y() - field.size.y(), field.center.y() + field.size.y())) {
    return false;
  }
  auto f = [&](double t) {
    const Eigen::Vector3d p = o + t * d;
    return p.z() - HeightfieldHeight(field, p.x(), p.y());
  };
  const double lipschitz = std::abs(d.z()) + slope * std::hypot(d.x(), d.y()) + 1e-12;
  double t = t0, ft = f(t);
  if (ft <= 0) return false;  // starts below the surface: seen from inside
  for (int iter = 0; iter < 2000 && t <= t1 && ft >= 1e-10; ++iter) {
    const double t_prev = t, f_prev = ft;
    t += std::max(ft / lipschitz, 0.05);
    ft = f(t);
    if (ft < 0) {  // bracketed in [t_prev, t]: Illinois regula falsi
      double a = t_prev, fa = f_prev, b = t, fb = ft;
      int side = 0;
      for (int k = 0; k < 100 && std::abs(ft) >= 1e-10 && b - a > 1e-12; ++k) {
        t = b - fb * (b - a) / (fb - fa);
        ft = f(t);
        if (ft > 0) {
          a = t, fa = ft;
          if (side == -1) fb *= 0.5;
          side = -1;
        } else {
          b = t, fb = ft;
          if (side == 1) fa *= 0.5;
          side = 1;
        }
      }
      ft = 0;  // converged: |f| < 1e-10, or the bracket is below 1e-12
      break;
    }
  }
  if (t > t1 || ft >= 1e-10) return false;
  const Eigen::Vector3d p = o + t * d;
  Eigen::Vector2d g;
  HeightfieldHeight(field, p.x(), p.y(), &g);
  *t_out = t;
  *n_out = Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
  return true;
}

bool IntersectPrimitive(const Primitive& prim, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                        double t_min, double* t_out, Eigen::Vector3d* n_out) {
  switch (prim.type) {
    case Primitive::Type::kGround: {
      if (std::abs(d.z()) < 1e-12) return false;
      const double t = (prim.center.z() - o.z()) / d.z();
      if (t <= t_min) return false;
      const Eigen::Vector3d p = o + t * d;
      if (std::abs(p.x() - prim.center.x()) > prim.size.x() ||
          std::abs(p.y() - prim.center.y()) > prim.size.y()) {
        return false;
      }
      *t_out = t;
      *n_out = Eigen::Vector3d::UnitZ();
      return true;
    }
    case Primitive::Type::kSphere: {
      const double r = prim.size.x();
      const Eigen::Vector3d oc = o - prim.center;
      const double b = oc.dot(d);
      const double c = oc.squaredNorm() - r * r;
      const double disc = b * b - c;  // d is unit length
      if (disc < 0) return false;
      const double sq = std::sqrt(disc);
      double t = -b - sq;
      if (t <= t_min) t = -b + sq;
      if (t <= t_min) return false;
      *t_out = t;
      *n_out = (o + t * d - prim.center) / r;
      return true;
    }
    case Primitive::Type::kBox: {
      const Eigen::Vector3d lo = ToBoxFrame(prim, o);
      const Eigen::Vector3d ld(std::cos(prim.yaw) * d.x() + std::sin(prim.yaw) * d.y(),
                               -std::sin(prim.yaw) * d.x() + std::cos(prim.yaw) * d.y(), d.z());
      double t0 = -std::numeric_limits<double>::infinity();
      double t1 = std::numeric_limits<double>::infinity();
      int axis0 = -1, axis1 = -1;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(ld(a)) < 1e-15) {
          if (std::abs(lo(a)) > prim.size(a)) return false;
          continue;
        }
        double ta = (-prim.size(a) - lo(a)) / ld(a);
        double tb = (prim.size(a) - lo(a)) / ld(a);
        if (ta > tb) std::swap(ta, tb);
        if (ta > t0) { t0 = ta; axis0 = a; }
        if (tb < t1) { t1 = tb; axis1 = a; }
      }
      if (t0 > t1) return false;
      double t = t0;
      int axis = axis0;
      if (t <= t_min) { t = t1; axis = axis1; }
      if (t <= t_min || axis < 0) return false;
      Eigen::Vector3d ln = Eigen::Vector3d::Zero();
      ln(axis) = (lo(axis) + t * ld(axis)) > 0 ? 1 : -1;
      *t_out = t;
      *n_out = FromBoxFrameDir(prim, ln);
      return true;
    }
    case Primitive::Type::kHeightfield: return IntersectHeightfield(prim, o, d, t_min, t_out, n_out);
  }
  return false;
}

double PrimitiveDistance(const Primitive& prim, const Eigen::Vector3d& p) {
  switch (prim.type) {
    case Primitive::Type::kGround: {
      const double dx = std::max(0.0, std::abs(p.x() - prim.center.x()) - prim.size.x());
      const double dy = std::max(0.0, std::abs(p.y() - prim.center.y()) - prim.size.y());
      const double dz = p.z() - prim.center.z();
      return std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    case Primitive::Type::kSphere: return std::abs((p - prim.center).norm() - prim.size.x());
    case Primitive::Type::kBox: {
      const Eigen::Vector3d q = ToBoxFrame(prim, p).cwiseAbs() - prim.size;
      const double outside = q.cwiseMax(0.0).norm();
      const double inside = std::min(q.maxCoeff(), 0.0);
      return std::abs(outside + inside);
    }
    case Primitive::Type::kHeightfield: {
      Eigen::Vector2d g;
      const double dz = p.z() - HeightfieldHeight(prim, p.x(), p.y(), &g);
      const double dx = std::max(0.0, std::abs(p.x() - prim.center.x()) - prim.size.x());
      const double dy = std::max(0.0, std::abs(p.y() - prim.center.y()) - prim.size.y());
      const double vertical = std::abs(dz) / std::sqrt(1.0 + g.squaredNorm());
      return std::sqrt(dx * dx + dy * dy + vertical * vertical);
    }
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace

std::optional<Hit> Scene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                    double t_min) const {
  std::optional<Hit> best;
  for (size_t i = 0; i < primitives.size(); ++i) {
    double t = 0;
    Eigen::Vector3d n;
    if (IntersectPrimitive(primitives[i], origin, dir, t_min, &t, &n) && (!best || t < best->t)) {
      best = Hit{t, origin + t * dir, n.dot(dir) > 0 ? -n : n, static_cast<int>(i)};
    }
  }
  return best;
}

double Scene::Distance(const Eigen::Vector3d& p) const {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& prim : primitives) d = std::min(d, PrimitiveDistance(prim, p));
  return d;
}

double HeightfieldHeight(const Primitive& field, double x, double y, Eigen::Vector2d* gradient) {
  double h = field.center.z();
  if (gradient) gradient->setZero();
  for (const auto& w : field.waves) {
    const double arg = w(0) * x + w(1) * y + w(2);
    h += w(3) * std::sin(arg);
    if (gradient) *gradient += w(3) * std::cos(arg) * Eigen::Vector2d(w(0), w(1));
  }
  return h;
}

namespace {

// Bilinear, wrapping lookup of texture `tex` at (u, v) in texture widths.
Eigen::Vector3d SampleTexture(const bridge::RgbImage& tex, double u, double v) {
  const double x = (u - std::floor(u)) * tex.width - 0.5, y = (v - std::floor(v)) * tex.height - 0.5;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const size_t plane = static_cast<size_t>(tex.width) * tex.height;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      const int xi = ((x0 + dx) % tex.width + tex.width) % tex.width;
      const int yi = ((y0 + dy) % tex.height + tex.height) % tex.height;
      const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      const size_t idx = static_cast<size_t>(yi) * tex.width + xi;
      for (int ch = 0; ch < 3; ++ch) c(ch) += w * tex.data[ch * plane + idx];
    }
  }
  return c;
}

}  // namespace

Eigen::Vector3d Scene::Albedo(const Hit& hit) const {
  const Material& m = primitives[hit.primitive].material;
  if (m.texture >= 0 && m.texture < static_cast<int>(textures.size())) {
    // Tri-planar: project along the dominant axis of the normal.
    const Eigen::Vector3d a = hit.normal.cwiseAbs();
    const double scale = m.frequency / 4.0;
    const Eigen::Vector3d& p = hit.point;
    double u = p.x(), v = p.y();
    if (a.x() >= a.y() && a.x() >= a.z()) {
      u = p.y();
      v = p.z();
    } else if (a.y() >= a.z()) {
      u = p.x();
      v = p.z();
    }
    const Eigen::Vector3d c = SampleTexture(textures[m.texture], u * scale, v * scale);
    return m.contrast == 1.0 ? c : Eigen::Vector3d((c.array() - 0.5) * m.contrast + 0.5);
  }
  double v = 0, amplitude = 0.5, total = 0;
  double f = m.frequency;
  for (int octave = 0; octave < 5; ++octave) {
    v += amplitude * ValueNoise(hit.point * f, m.seed + 17u * octave);
    total += amplitude;
    amplitude *= 0.6;
    f *= 2.03;
  }
  v /= total;
  // Contrast stretch so that the mid tones do not dominate.
  v = std::clamp((v - 0.5) * 2.2 + 0.5, 0.0, 1.0);
  if (m.contrast != 1.0) v = 0.5 + m.contrast * (v - 0.5);
  return m.color_a * v + m.color_b * (1 - v);
}

namespace {

// A light and a dark random colour mixed by noise of base frequency in
// [frequency_min, frequency_min + frequency_span). Draw order fixed (recipe v0).
Material RandomMaterial(std::mt19937& rng, double frequency_min, double frequency_span) {
  std::uniform_real_distribution<double> u(0, 1);
  Material m;
  m.color_a = Eigen::Vector3d(0.55 + 0.45 * u(rng), 0.55 + 0.45 * u(rng), 0.55 + 0.45 * u(rng));
  m.color_b = Eigen::Vector3d(0.35 * u(rng), 0.35 * u(rng), 0.35 * u(rng));
  m.frequency = frequency_min + frequency_span * u(rng);
  m.seed = static_cast<uint32_t>(rng());
  return m;
}

}  // namespace

Scene MakeObjectScene(uint32_t seed, double extent) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto random_material = [&]() { return RandomMaterial(rng, 3.0, 4.0); };
  Scene scene;
  Primitive ground;
  ground.type = Primitive::Type::kGround;
  ground.size = Eigen::Vector3d(extent, extent, 0);
  ground.material = random_material();
  scene.primitives.push_back(ground);
  const int num_objects = 4 + static_cast<int>(rng() % 3);
  for (int i = 0; i < num_objects; ++i) {
    Primitive prim;
    const double r = 0.6 * extent * std::sqrt(u(rng));
    const double phi = 2 * M_PI * u(rng);
    const double x = r * std::cos(phi), y = r * std::sin(phi);
    if (i % 2 == 0) {
      prim.type = Primitive::Type::kBox;
      prim.size = Eigen::Vector3d(0.15 + 0.3 * u(rng), 0.15 + 0.3 * u(rng), 0.1 + 0.35 * u(rng)) *
                  (extent / 2.0);
      prim.center = Eigen::Vector3d(x, y, prim.size.z());
      prim.yaw = M_PI * u(rng);
    } else {
      prim.type = Primitive::Type::kSphere;
      const double radius = (0.15 + 0.25 * u(rng)) * (extent / 2.0);
      prim.size = Eigen::Vector3d(radius, radius, radius);
      prim.center = Eigen::Vector3d(x, y, radius * (0.4 + 0.6 * u(rng)));
    }
    prim.material = random_material();
    scene.primitives.push_back(prim);
  }
  return scene;
}

Scene MakeWalkScene(uint32_t seed, double extent) {
  std::mt19937 rng(seed ^ 0x5A17u);
  std::uniform_real_distribution<double> u(0, 1);
  auto random_material = [&](double frequency) { return RandomMaterial(rng, 0.7 * frequency, 0.6 * frequency); };
  Scene scene;
  Primitive terrain;
  terrain.type = Primitive::Type::kHeightfield;
  terrain.size = Eigen::Vector3d(extent, extent, 0);
  for (int i = 0; i < 4; ++i) {
    const double k = (0.15 + 0.35 * u(rng)) * (i + 1);
    const double angle = 2 * M_PI * u(rng);
    terrain.waves.emplace_back(k * std::cos(angle), k * std::sin(angle), 2 * M_PI * u(rng),
                               0.25 / (i + 1) * (0.5 + u(rng)));
  }
  terrain.material = random_material(2.0);
  scene.primitives.push_back(terrain);
  // Buildings along the street (their base sunk below the terrain).
  const int num_buildings = 5 + static_cast<int>(rng() % 4);
  for (int i = 0; i < num_buildings; ++i) {
    Primitive box;
    box.type = Primitive::Type::kBox;
    const double x = -9.0 + 18.0 * (i + 0.2 + 0.6 * u(rng)) / num_buildings;
    const double y = 2.0 + 5.0 * u(rng);
    box.size = Eigen::Vector3d(0.6 + 0.9 * u(rng), 0.6 + 0.9 * u(rng), 0.8 + 1.6 * u(rng));
    box.center = Eigen::Vector3d(x, y, HeightfieldHeight(terrain, x, y) + box.size.z() - 0.6);
    box.yaw = 0.5 * (u(rng) - 0.5);
    box.material = random_material(3.0);
    scene.primitives.push_back(box);
  }
  // Shrubs between the street and the buildings.
  const int num_shrubs = 3 + static_cast<int>(rng() % 4);
  for (int i = 0; i < num_shrubs; ++i) {
    Primitive sphere;
    sphere.type = Primitive::Type::kSphere;
    const double x = -8.0 + 16.0 * u(rng), y = -1.0 + 2.5 * u(rng);
    const double r = 0.3 + 0.4 * u(rng);
    sphere.size = Eigen::Vector3d(r, r, r);
    sphere.center = Eigen::Vector3d(x, y, HeightfieldHeight(terrain, x, y) + 0.6 * r);
    sphere.material = random_material(6.0);
    scene.primitives.push_back(sphere);
  }
  return scene;
}

void ApplyRichAppearance(uint32_t seed, std::vector<bridge::RgbImage> textures, Scene* scene) {
  std::mt19937 rng(seed * 2654435761u + 99u);
  std::uniform_real_distribution<double> u(0, 1);
  scene->textures = std::move(textures);
  const int num_textures = static_cast<int>(scene->textures.size());
  for (size_t i = 0; i < scene->primitives.size(); ++i) {
    Material& m = scene->primitives[i].material;
    const double kind = u(rng);
    const double pick = u(rng), gloss = u(rng), shininess = u(rng);
    if (kind < 0.4 && num_textures > 0) {
      m.texture = std::min(num_textures - 1, static_cast<int>(pick * num_textures));
    } else if (kind < 0.55 && i > 0) {
      m.contrast = 0.06;  // nearly uniform paint: little to match on
    }
    if (gloss < 0.3) {
      m.specular = 0.25 + 0.5 * gloss / 0.3;  // glossy / reflective
      m.shininess = 20.0 + 80.0 * shininess;
    }
  }
}

std::vector<bridge::RgbImage> LoadTextures(const std::string& dir, const std::vector<std::string>& names) {
  std::vector<std::string> paths;
  std::error_code ec;
  if (dir.empty() || !std::filesystem::is_directory(dir, ec)) return {};
  if (!names.empty()) {
    for (const auto& name : names) {
      const std::string path = bridge::JoinPaths(dir, name);
      if (bridge::FileExists(path)) paths.push_back(path);
    }
  } else {
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
      const std::string ext = entry.path().extension().string();
      if (entry.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg")) {
        paths.push_back(entry.path().string());
      }
    }
  }
  std::sort(paths.begin(), paths.end());
  std::vector<bridge::RgbImage> textures;
  for (const auto& path : paths) {
    bridge::RgbImage image = bridge::ReadRgbImage(path);
    const int long_side = std::max(image.width, image.height);
    if (long_side < 32) continue;
    if (long_side > 256) {
      const double s = 256.0 / long_side;
      image = bridge::ResizeRgbImage(image, std::max(8, static_cast<int>(image.width * s)),
                                     std::max(8, static_cast<int>(image.height * s)));
    }
    textures.push_back(std::move(image));
  }
  return textures;
}

std::vector<bridge::RgbImage> DefaultTextures() {
  // CC0 Textures (brick, grass, gravel), CC0 photographs (camera, chelsea,
  // coffee), public domain (astronaut: NASA; rocket: SpaceX).
  return LoadTextures("/usr/lib/python3/dist-packages/skimage/data",
                      {"brick.png", "grass.png", "gravel.png", "camera.png", "chelsea.png", "coffee.png",
                       "astronaut.png", "rocket.jpg"});
}

}  // namespace wtmvs::synth
