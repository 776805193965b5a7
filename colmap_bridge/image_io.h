// Image loading for the network: RGB float images in [0, 1], planar [3, H, W]
// (ready for torch::from_blob), resized so that H and W are multiples of what
// the network needs, with the camera rescaled to match.
#pragma once

#include <string>
#include <vector>

#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"

namespace wtmvs::bridge {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<float> data;  // planar R, G, B planes, each height * width
};

// Reads any image OpenCV can decode (grey and alpha are converted to RGB).
// Throws InputError naming the file if it is missing or undecodable.
RgbImage ReadRgbImage(const std::string& path);

// Writes an RGB image (values clamped to [0, 1], 8 bit) atomically.
void WriteRgbImage(const std::string& path, const RgbImage& image);

// Encodes as JPEG at `quality` (1-100) and decodes again: the compression
// artefacts of a camera's JPEG output.
RgbImage JpegRoundTrip(const RgbImage& image, int quality);

// Resamples to new_width x new_height (area averaging when shrinking,
// bilinear when enlarging).
RgbImage ResizeRgbImage(const RgbImage& image, int new_width, int new_height);

// One PNG a person reads, written atomically: `image` (resized to the map
// size) | depth coloured (turbo) over the 2nd-98th percentile of its own
// valid values | confidence over [0, 1]; black where depth <= 0, and a
// colour bar with its values under each map.
void WriteDepthPreviewPanel(const std::string& path, const RgbImage& image, const Mat& depth,
                            const Mat& confidence);

struct NetworkSizeOptions {
  // Longest side after resizing; <= 0 keeps the image size.
  int max_image_size = -1;
  // Width and height are rounded to multiples of this (>= 1).
  int size_multiple = 32;

  void Check() const;  // throws std::invalid_argument
};

// The network input size for an image of width x height: scaled to fit
// max_image_size (never enlarged), each side then rounded to the nearest
// multiple of size_multiple (at least one multiple).
void ComputeNetworkSize(int width, int height, const NetworkSizeOptions& options,
                        int* new_width, int* new_height);

struct NetworkInput {
  RgbImage image;
  MvsCamera camera;  // K scaled per axis to the resized image
};

// Reads, resizes and rescales K exactly as `stereo_fusion` will (per-axis
// factor = map size / image size). The camera's size must match the file.
NetworkInput LoadNetworkInput(const std::string& path, const MvsCamera& camera,
                              const NetworkSizeOptions& options);

}  // namespace wtmvs::bridge
