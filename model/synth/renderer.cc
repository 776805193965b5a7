#include "model/synth/renderer.h"

#include <algorithm>
#include <random>

namespace wtmvs::synth {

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
          const double diffuse = std::max(0.0, hit->normal.dot(light));
          color += scene.Albedo(*hit) * (options.ambient + (1 - options.ambient) * diffuse);
        }
      }
      color *= options.exposure / (ss * ss);
      for (int c = 0; c < 3; ++c) {
        double v = color(c);
        if (options.noise_sigma > 0) v += options.noise_sigma * noise(rng);
        view.image.data[c * plane + static_cast<size_t>(row) * w + col] =
            static_cast<float>(std::clamp(v, 0.0, 1.0));
      }
    }
  }
  return view;
}

}  // namespace wtmvs::synth
