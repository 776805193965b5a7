// Renders an analytic Scene into a pinhole view (MVS pixel convention):
// colour image (Lambertian + Blinn-Phong specular, optional cast shadows,
// exposure and white balance, blur, noise, JPEG artefacts),
// exact depth (camera z, 0 where empty) and exact normals (camera frame,
// unit, facing the camera, (0,0,0) where empty).
#pragma once

#include <cstdint>

#include "colmap_bridge/image_io.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"
#include "model/synth/scene.h"

namespace wtmvs::synth {

struct RenderOptions {
  // Supersampling per axis for the colour image (depth is the pixel centre).
  int supersampling = 2;
  // Direction towards the light, world frame.
  Eigen::Vector3d light_dir = Eigen::Vector3d(0.4, 0.3, 1.0);
  double ambient = 0.35;
  // Multiplies the image (per-view exposure change).
  double exposure = 1.0;
  // Standard deviation of additive Gaussian sensor noise, in [0, 1] units.
  double noise_sigma = 0.0;
  uint32_t noise_seed = 0;
  // Gaussian blur of the colour image (pixels; 0: none), e.g. defocus.
  double blur_sigma = 0.0;
  // Background colour where no surface is hit.
  Eigen::Vector3d background = Eigen::Vector3d(0.5, 0.55, 0.6);
  // Cast shadows: a point is lit only if the ray towards the light reaches
  // no primitive with casts_shadow.
  bool shadows = false;
  // Per-channel gain (white balance), applied with the exposure.
  Eigen::Vector3d white_balance = Eigen::Vector3d::Ones();
  // JPEG round trip at this quality (1-100) after the noise; 0: none.
  int jpeg_quality = 0;
};

struct RenderedView {
  bridge::RgbImage image;
  bridge::Mat depth;   // [H, W, 1]
  bridge::Mat normal;  // [H, W, 3]
};

RenderedView Render(const Scene& scene, const bridge::MvsCamera& camera,
                    const RenderOptions& options);

// The world ray through pixel (col, row).
void PixelRay(const bridge::MvsCamera& camera, double col, double row, Eigen::Vector3d* origin,
              Eigen::Vector3d* dir);

}  // namespace wtmvs::synth
