#include "model/synth/renderer.h"

#include <algorithm>
#include <cmath>
#include <vector>
#include <random>

namespace wtmvs::synth {

namespace {

// Separable Gaussian blur with clamped borders of a planar 3-channel w x h
// buffer, in place.
void GaussianBlur(double sigma, int w, int h, std::vector<double>* image) {
  const int radius = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<double> kernel(2 * radius + 1);
  double total = 0;
  for (int i = -radius; i <= radius; ++i) total += kernel[i + radius] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& k : kernel) k /= total;
  std::vector<double> tmp(static_cast<size_t>(w) * h);
  for (int c = 0; c < 3; ++c) {
    double* p = image->data() + static_cast<size_t>(c) * w * h;
    for (int r = 0; r < h; ++r) {
      for (int x = 0; x < w; ++x) {
        double v = 0;
        for (int i = -radius; i <= radius; ++i) v += kernel[i + radius] * p[r * w + std::clamp(x + i, 0, w - 1)];
        tmp[static_cast<size_t>(r) * w + x] = v;
      }
    }
    for (int r = 0; r < h; ++r) {
      for (int x = 0; x < w; ++x) {
        double v = 0;
        for (int i = -radius; i <= radius; ++i) v += kernel[i + radius] * tmp[std::clamp(r + i, 0, h - 1) * w + x];
        p[static_cast<size_t>(r) * w + x] = v;
      }
    }
  }
}

}  // namespace

void PixelRay(const bridge::MvsCamera& camera, double col, double row, Eigen::Vector3d* origin,
              Eigen::Vector3d* dir) {
  const Eigen::Vector3d d_cam = camera.K.inverse() * Eigen::Vector3d(col, row, 1.0);
  *origin = camera.Center();
  *dir = (camera.R.transpose() * d_cam).normalized();
}

RenderedView Render(const Scene& scene, const bridge::MvsCamera& camera,
                    const RenderOptions& options) {
  const int w = camera.width, h = camera.height;
  RenderedView view;
  view.image.width = w;
  view.image.height = h;
  view.image.data.assign(static_cast<size_t>(3) * w * h, 0.f);
  view.depth = bridge::Mat(w, h, 1, 0.f);
  view.normal = bridge::Mat(w, h, 3, 0.f);
  const Eigen::Vector3d light = options.light_dir.normalized();
  const int ss = std::max(1, options.supersampling);
  const size_t plane = static_cast<size_t>(w) * h;
  std::mt19937 rng(options.noise_seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> linear(3 * plane, 0.0);

  for (int row = 0; row < h; ++row) {
    for (int col = 0; col < w; ++col) {
      Eigen::Vector3d origin, dir;
      PixelRay(camera, col, row, &origin, &dir);
      if (const auto hit = scene.Intersect(origin, dir)) {
        const Eigen::Vector3d x_cam = camera.R * hit->point + camera.t;
        view.depth.At(row, col) = static_cast<float>(x_cam.z());
        const Eigen::Vector3d n_cam = camera.R * hit->normal;
        for (int c = 0; c < 3; ++c) view.normal.At(row, col, c) = static_cast<float>(n_cam(c));
      }
      Eigen::Vector3d color = Eigen::Vector3d::Zero();
      for (int sy = 0; sy < ss; ++sy) {
        for (int sx = 0; sx < ss; ++sx) {
          const double dc = (sx + 0.5) / ss - 0.5, dr = (sy + 0.5) / ss - 0.5;
          PixelRay(camera, col + dc, row + dr, &origin, &dir);
          const auto hit = scene.Intersect(origin, dir);
          if (!hit) {
            color += options.background;
            continue;
          }
          double diffuse = std::max(0.0, hit->normal.dot(light));
          if (options.shadows && diffuse > 0) {
            const auto blocker = scene.Intersect(hit->point + 1e-7 * hit->normal, light, 1e-7);
            if (blocker && scene.primitives[blocker->primitive].casts_shadow) diffuse = 0;
          }
          color += scene.Albedo(*hit) * (options.ambient + (1 - options.ambient) * diffuse);
          const Material& material = scene.primitives[hit->primitive].material;
          if (material.specular > 0 && (diffuse > 0 || !options.shadows)) {
            const Eigen::Vector3d half = (light - dir).normalized();
            color += Eigen::Vector3d::Constant(
                material.specular * std::pow(std::max(0.0, hit->normal.dot(half)), material.shininess));
          }
        }
      }
      color = color.cwiseProduct(options.white_balance) * (options.exposure / (ss * ss));
      for (int c = 0; c < 3; ++c) {
        linear[c * plane + static_cast<size_t>(row) * w + col] = color(c);
      }
    }
  }
  if (options.blur_sigma > 0) GaussianBlur(options.blur_sigma, w, h, &linear);
  // Noise after blur (sensor noise is not blurred); same draw order as before.
  for (int row = 0; row < h; ++row) {
    for (int col = 0; col < w; ++col) {
      for (int c = 0; c < 3; ++c) {
        const size_t idx = c * plane + static_cast<size_t>(row) * w + col;
        double v = linear[idx];
        if (options.noise_sigma > 0) v += options.noise_sigma * noise(rng);
        view.image.data[idx] = static_cast<float>(std::clamp(v, 0.0, 1.0));
      }
    }
  }
  if (options.jpeg_quality > 0) view.image = bridge::JpegRoundTrip(view.image, options.jpeg_quality);
  return view;
}

}  // namespace wtmvs::synth
