#include "model/synth/texture_pool.h"

#include <map>
#include <mutex>
#include <stdexcept>

#include "colmap_bridge/file_utils.h"
#include "model/synth/scene.h"

namespace wtmvs::synth {

namespace {

struct Source {
  const char* dir;
  const char* package;
  const char* licence;
  std::vector<const char*> names;
};

// Photographs only (no renders, logos, charts); licences from each package's
// copyright file or, for skimage, its data/_fetchers.py.
const std::vector<Source>& Sources() {
  static const std::vector<Source> sources = {
      {"/usr/lib/python3/dist-packages/skimage/data", "python3-skimage", "CC0 / public domain",
       {"astronaut.png", "brick.png", "camera.png", "chelsea.png", "coffee.png", "coins.png", "grass.png",
        "gravel.png", "hubble_deep_field.jpg", "moon.png", "rocket.jpg", "retina.jpg"}},
      {"/usr/share/doc/opencv-doc/examples/data", "opencv-doc", "Apache-2.0 AND BSD-3-Clause (package)",
       {"apple.jpg", "baboon.jpg", "basketball1.png", "board.jpg", "box_in_scene.png", "building.jpg",
        "butterfly.jpg", "ela_original.jpg", "fruits.jpg", "graf1.png", "graf3.png", "home.jpg", "leuvenA.jpg",
        "leuvenB.jpg", "messi5.jpg", "orange.jpg", "rubberwhale1.png", "smarties.png", "squirrel_cls.jpg",
        "starry_night.jpg", "stuff.jpg", "aero1.jpg"}},
      {"/usr/share/backgrounds/mate/nature", "mate-backgrounds", "GPL-2+",
       {"Aqua.jpg", "Blinds.jpg", "Dune.jpg", "FreshFlower.jpg", "Garden.jpg", "GreenMeadow.jpg", "LadyBird.jpg",
        "RainDrops.jpg", "Storm.jpg", "TwoWings.jpg", "Wood.jpg", "YellowFlower.jpg"}},
      {"/usr/share/backgrounds", "lomiri-wallpapers-16.04", "CC-BY-4.0 / CC-BY-SA-4.0 / CC0-1.0 (per file)",
       {"Bridge_by_Sander_Klootwijk.jpg", "Dragonfly_by_Bolly.jpg", "Picture_0B_by_freespace.jpg",
        "Picture_1A_by_freespace.jpg", "Wine_by_Jakkub_Mede.jpg", "aitzgorri_by_Aitzol_Berasategi.jpg",
        "analogpattern_by_Peter_Nerlich.jpg", "free_by_Peter_Nerlich.jpg", "friends_by_Aitzol_Berasategi.jpg",
        "greentock_by_Peter_Nerlich.jpg", "life_by_Aitzol_Berasategi.jpg",
        "picosdeeuropa_by_Aitzol_Berasategi.jpg", "seeding_by_Clements_Engelhardt.jpg",
        "sunset_by_Aitzol_Berasategi.jpg", "umang_by_Abhishek_Mudgal.jpg"}},
  };
  return sources;
}

}  // namespace

TextureSplit ParseTextureSplit(const std::string& name) {
  if (name == "train") return TextureSplit::kTrain;
  if (name == "val") return TextureSplit::kValidation;
  if (name == "all") return TextureSplit::kAll;
  throw std::invalid_argument("texture split must be train, val or all, got '" + name + "'");
}

namespace {

// Validation-half images that show the same scene as a training-half image
// (the other view of an OpenCV pair): left out, so that the halves share no
// content. Leaving them out keeps every other image on its side.
bool IsNearDuplicateOfTraining(const std::string& name) { return name == "graf1.png" || name == "leuvenB.jpg"; }

}  // namespace

const std::vector<PoolTexture>& TexturePoolManifest() {
  static const std::vector<PoolTexture> manifest = [] {
    std::vector<PoolTexture> list;
    for (const Source& source : Sources()) {
      for (size_t i = 0; i < source.names.size(); ++i) {
        if (IsNearDuplicateOfTraining(source.names[i])) continue;
        list.push_back({source.dir, source.names[i], source.package, source.licence, i % 2 == 1});
      }
    }
    return list;
  }();
  return manifest;
}

const std::vector<bridge::RgbImage>& TexturePool(TextureSplit split) {
  static std::mutex mutex;
  static std::map<TextureSplit, std::vector<bridge::RgbImage>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(split);
  if (it != cache.end()) return it->second;
  std::vector<bridge::RgbImage> textures;
  for (const PoolTexture& texture : TexturePoolManifest()) {
    const bool wanted = split == TextureSplit::kAll || texture.validation == (split == TextureSplit::kValidation);
    if (!wanted) continue;
    std::vector<bridge::RgbImage> one = LoadTextures(texture.dir, {texture.name}, /*long_side=*/384);
    for (auto& image : one) textures.push_back(std::move(image));
  }
  return cache.emplace(split, std::move(textures)).first->second;
}

}  // namespace wtmvs::synth
