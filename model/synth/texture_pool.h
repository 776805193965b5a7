// The photo-texture pool of training recipe v1: real photographs that Debian
// packages ship (python3-skimage, opencv-doc, mate-backgrounds,
// lomiri-wallpapers-16.04), listed by name with their licences, and split
// into a training and a validation half (alternating in the listed order
// within each package). Validation images are never rendered into training
// data. The Middlebury pairs (skimage's motorcycle_*, opencv-doc's aloe*)
// are not in the pool: they are evaluation images.
#pragma once

#include <string>
#include <vector>

#include "colmap_bridge/image_io.h"

namespace wtmvs::synth {

enum class TextureSplit { kTrain, kValidation, kAll };

// "train" | "val" | "all"; throws std::invalid_argument otherwise.
TextureSplit ParseTextureSplit(const std::string& name);

struct PoolTexture {
  std::string dir;      // installed folder
  std::string name;     // file name in dir
  std::string package;  // Debian package that ships it
  std::string licence;
  bool validation = false;
};

// Every listed texture, installed or not, in the listed order.
const std::vector<PoolTexture>& TexturePoolManifest();

// The installed textures of a split, loaded once per process and reduced to
// at most `long_side` pixels (see LoadTextures); empty when none of the
// packages is installed.
const std::vector<bridge::RgbImage>& TexturePool(TextureSplit split);

}  // namespace wtmvs::synth
