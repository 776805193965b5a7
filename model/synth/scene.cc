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

// Local frame of a box or cylinder: local = yaw^T * rotation^T * (p - center).
Eigen::Vector3d ToLocalDir(const Primitive& prim, const Eigen::Vector3d& v) {
  const Eigen::Vector3d r = prim.rotated ? Eigen::Vector3d(prim.rotation.transpose() * v) : v;
  const double c = std::cos(prim.yaw), s = std::sin(prim.yaw);
  return Eigen::Vector3d(c * r.x() + s * r.y(), -s * r.x() + c * r.y(), r.z());
}

Eigen::Vector3d ToBoxFrame(const Primitive& box, const Eigen::Vector3d& p) {
  return ToLocalDir(box, p - box.center);
}

Eigen::Vector3d FromBoxFrameDir(const Primitive& box, const Eigen::Vector3d& v) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const Eigen::Vector3d r(c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z());
  return box.rotated ? Eigen::Vector3d(box.rotation * r) : r;
}

// Capped cylinder in its local frame (axis z, radius r, half length h).
bool IntersectCylinder(const Primitive& prim, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                       double* t_out, Eigen::Vector3d* n_out) {
  const Eigen::Vector3d lo = ToBoxFrame(prim, o), ld = ToLocalDir(prim, d);
  const double r = prim.size.x(), h = prim.size.z();
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d normal;
  const double a = ld.x() * ld.x() + ld.y() * ld.y();
  if (a > 1e-15) {
    const double b = lo.x() * ld.x() + lo.y() * ld.y();
    const double c = lo.x() * lo.x() + lo.y() * lo.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double sq = std::sqrt(disc);
      for (const double t : {(-b - sq) / a, (-b + sq) / a}) {
        const double z = lo.z() + t * ld.z();
        if (t > t_min && t < best && std::abs(z) <= h) {
          best = t;
          normal = Eigen::Vector3d(lo.x() + t * ld.x(), lo.y() + t * ld.y(), 0) / r;
        }
      }
    }
  }
  if (std::abs(ld.z()) > 1e-15) {
    for (const double cap : {-h, h}) {
      const double t = (cap - lo.z()) / ld.z();
      const double x = lo.x() + t * ld.x(), y = lo.y() + t * ld.y();
      if (t > t_min && t < best && x * x + y * y <= r * r) {
        best = t;
        normal = Eigen::Vector3d(0, 0, cap > 0 ? 1 : -1);
      }
    }
  }
  if (!std::isfinite(best)) return false;
  *t_out = best;
  *n_out = FromBoxFrameDir(prim, normal);
  return true;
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
      const Eigen::Vector3d ld = ToLocalDir(prim, d);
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
    case Primitive::Type::kCylinder: return IntersectCylinder(prim, o, d, t_min, t_out, n_out);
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
    case Primitive::Type::kCylinder: {
      const Eigen::Vector3d q = ToBoxFrame(prim, p);
      const Eigen::Vector2d e(std::hypot(q.x(), q.y()) - prim.size.x(), std::abs(q.z()) - prim.size.z());
      return std::abs(std::min(e.maxCoeff(), 0.0) + e.cwiseMax(0.0).norm());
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
    const Eigen::Vector3d c = SampleTexture(textures[m.texture], u * scale, v * scale).cwiseProduct(m.tint);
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

// Rolling terrain of half size `extent`: four sine waves, wave number
// (k_min + k_span * u) * (i + 1), amplitude `amplitude` / (i + 1) * (0.5 + u).
// Draw order fixed (walk scenes).
Primitive RandomTerrain(std::mt19937& rng, double extent, double k_min, double k_span, double amplitude) {
  std::uniform_real_distribution<double> u(0, 1);
  Primitive terrain;
  terrain.type = Primitive::Type::kHeightfield;
  terrain.size = Eigen::Vector3d(extent, extent, 0);
  for (int i = 0; i < 4; ++i) {
    const double k = (k_min + k_span * u(rng)) * (i + 1);
    const double angle = 2 * M_PI * u(rng);
    terrain.waves.emplace_back(k * std::cos(angle), k * std::sin(angle), 2 * M_PI * u(rng),
                               amplitude / (i + 1) * (0.5 + u(rng)));
  }
  return terrain;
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
  Primitive terrain = RandomTerrain(rng, extent, 0.15, 0.35, 0.25);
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

namespace {

// A uniformly distributed random rotation (from a normalised Gaussian quaternion).
Eigen::Matrix3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  if (q.norm() < 1e-9) q = Eigen::Quaterniond::Identity();
  return q.normalized().toRotationMatrix();
}

// One floating object of the v1 cluster at `center`.
Primitive RandomFloatingObject(std::mt19937& rng, const Eigen::Vector3d& center) {
  std::uniform_real_distribution<double> u(0, 1);
  Primitive prim;
  prim.center = center;
  const double kind = u(rng);
  if (kind < 0.35) {
    prim.type = Primitive::Type::kBox;
    prim.size = Eigen::Vector3d(0.08 + 0.45 * u(rng), 0.08 + 0.45 * u(rng), 0.08 + 0.45 * u(rng));
  } else if (kind < 0.6) {
    prim.type = Primitive::Type::kSphere;
    const double r = 0.1 + 0.45 * u(rng);
    prim.size = Eigen::Vector3d(r, r, r);
  } else if (kind < 0.85) {
    prim.type = Primitive::Type::kCylinder;  // cylinders and discs
    prim.size = Eigen::Vector3d(0.1 + 0.4 * u(rng), 0, 0.04 + 0.5 * u(rng));
  } else {
    prim.type = Primitive::Type::kCylinder;  // thin rods
    prim.size = Eigen::Vector3d(0.02 + 0.05 * u(rng), 0, 0.4 + 0.8 * u(rng));
  }
  if (prim.type != Primitive::Type::kSphere) {
    prim.rotated = true;
    prim.rotation = RandomRotation(rng);
  }
  return prim;
}

}  // namespace

Scene MakeClutterScene(uint32_t seed, int* background) {
  std::mt19937 rng(seed * 747796405u + 2891336453u);
  std::uniform_real_distribution<double> u(0, 1);
  auto random_material = [&](double frequency) { return RandomMaterial(rng, 0.6 * frequency, 0.8 * frequency); };
  Scene scene;
  const double pick = u(rng);
  const int kind = pick < 0.45 ? 0 : (pick < 0.8 ? 1 : 2);
  if (background) *background = kind;
  if (kind == 0) {  // a room seen from inside; the floor is z = 0
    Primitive room;
    room.type = Primitive::Type::kBox;
    room.size = Eigen::Vector3d(7.5 + 3.5 * u(rng), 7.5 + 3.5 * u(rng), 3.6 + 2.0 * u(rng));
    room.center = Eigen::Vector3d(0, 0, room.size.z());
    room.yaw = 2 * M_PI * u(rng);
    room.casts_shadow = false;
    room.material = random_material(2.0);
    scene.primitives.push_back(room);
  } else if (kind == 1) {  // rolling terrain under the sky
    Primitive terrain = RandomTerrain(rng, 20.0, 0.1, 0.3, 0.2);
    terrain.material = random_material(1.5);
    scene.primitives.push_back(terrain);
  } else {  // a ground plane ringed by buildings
    Primitive ground;
    ground.type = Primitive::Type::kGround;
    ground.size = Eigen::Vector3d(20, 20, 0);
    ground.material = random_material(2.0);
    scene.primitives.push_back(ground);
    const int num_buildings = 6 + static_cast<int>(rng() % 6);
    for (int i = 0; i < num_buildings; ++i) {
      Primitive box;
      box.type = Primitive::Type::kBox;
      const double phi = 2 * M_PI * (i + 0.8 * u(rng)) / num_buildings;
      const double dist = 9.0 + 5.0 * u(rng);
      box.size = Eigen::Vector3d(0.8 + 1.5 * u(rng), 0.8 + 1.5 * u(rng), 1.0 + 3.0 * u(rng));
      box.center = Eigen::Vector3d(dist * std::cos(phi), dist * std::sin(phi), box.size.z());
      box.yaw = 2 * M_PI * u(rng);
      box.material = random_material(2.5);
      scene.primitives.push_back(box);
    }
  }
  const int num_objects = 10 + static_cast<int>(rng() % 21);
  for (int i = 0; i < num_objects; ++i) {
    const double r = 2.2 * std::sqrt(u(rng)), phi = 2 * M_PI * u(rng);
    const Eigen::Vector3d center(r * std::cos(phi), r * std::sin(phi), 0.15 + 2.2 * u(rng));
    Primitive prim = RandomFloatingObject(rng, center);
    prim.material = random_material(3.0 + 5.0 * u(rng));
    scene.primitives.push_back(prim);
  }
  return scene;
}

AppearanceMix RichMix() { return AppearanceMix(); }

AppearanceMix PhotoMix() {
  AppearanceMix mix;
  mix.photo_share = 0.5;
  mix.low_texture_share = 0.12;
  mix.gloss_share = 0.25;
  mix.scale_range = 3.0;
  mix.tint = 0.15;
  return mix;
}

AppearanceMix WithLowTextureShare(AppearanceMix mix, double share) {
  mix.low_texture_share = std::clamp(share, 0.0, 1.0);
  mix.photo_share = std::min(mix.photo_share, 1.0 - mix.low_texture_share);
  return mix;
}

void ApplyRichAppearance(uint32_t seed, std::vector<bridge::RgbImage> textures, Scene* scene,
                         const AppearanceMix& mix) {
  std::mt19937 rng(seed * 2654435761u + 99u);
  // Draws of the v1 extras come from a second stream, so that the rich
  // appearance keeps its v0 draws.
  std::mt19937 extra(seed * 40503u + 7u);
  std::uniform_real_distribution<double> u(0, 1);
  scene->textures = std::move(textures);
  const int num_textures = static_cast<int>(scene->textures.size());
  const double low_texture_end = mix.photo_share + mix.low_texture_share;
  for (size_t i = 0; i < scene->primitives.size(); ++i) {
    Material& m = scene->primitives[i].material;
    const double kind = u(rng);
    const double pick = u(rng), gloss = u(rng), shininess = u(rng);
    if (kind < mix.photo_share && num_textures > 0) {
      m.texture = std::min(num_textures - 1, static_cast<int>(pick * num_textures));
      if (mix.scale_range > 1.0) m.frequency *= std::pow(mix.scale_range, 2 * u(extra) - 1);
      if (mix.tint > 0) {
        for (int c = 0; c < 3; ++c) m.tint(c) = 1.0 + mix.tint * (2 * u(extra) - 1);
      }
    } else if (kind < low_texture_end && i > 0) {
      m.contrast = 0.06;  // nearly uniform paint: little to match on
    }
    if (gloss < mix.gloss_share) {
      m.specular = 0.25 + 0.5 * gloss / mix.gloss_share;  // glossy / reflective
      m.shininess = 20.0 + 80.0 * shininess;
    }
  }
}

std::vector<bridge::RgbImage> LoadTextures(const std::string& dir, const std::vector<std::string>& names,
                                           int long_side_max) {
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
    if (long_side > long_side_max) {
      const double s = static_cast<double>(long_side_max) / long_side;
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
