#include "model/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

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

Eigen::Vector3d Scene::Albedo(const Hit& hit) const {
  const Material& m = primitives[hit.primitive].material;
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
  return m.color_a * v + m.color_b * (1 - v);
}

Scene MakeObjectScene(uint32_t seed, double extent) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto random_material = [&]() {
    Material m;
    m.color_a = Eigen::Vector3d(0.55 + 0.45 * u(rng), 0.55 + 0.45 * u(rng), 0.55 + 0.45 * u(rng));
    m.color_b = Eigen::Vector3d(0.35 * u(rng), 0.35 * u(rng), 0.35 * u(rng));
    m.frequency = 3.0 + 4.0 * u(rng);
    m.seed = static_cast<uint32_t>(rng());
    return m;
  };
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

}  // namespace wtmvs::synth
